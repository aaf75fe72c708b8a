# Camera backends (hal/camera.hpp): the simulated camera. Its own library so
# that nothing else in the HAL pulls in the renderer.
obms_library(obms_hal_camera
  SOURCES sim_camera.cpp v4l2_camera.cpp
  DEPS obms_hal obms_sim)
