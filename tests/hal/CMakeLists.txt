obms_test(test_hal_fake SOURCES test_lifecycle.cpp DEPS obms_hal)
# The camera interface's simulated backend (issue 30).
obms_test(test_hal_camera SOURCES test_camera.cpp test_v4l2_camera.cpp DEPS obms_hal_camera)
# Each backend's tests in the folder of the backend (hal/<backend>).
add_subdirectory(boards)
add_subdirectory(can)
add_subdirectory(i2c)
add_subdirectory(serial)
add_subdirectory(sim)
