# The HAL interface (obms_hal) and its backends. Each backend is a sibling
# folder with its own CMakeLists.txt building obms_hal_<name>, linking obms_hal.
obms_library(obms_hal
  SOURCES robot.cpp fake/fake_robot.cpp
  DEPS obms_common)

file(GLOB hal_backend_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(list ${hal_backend_lists})
  get_filename_component(backend ${list} DIRECTORY)
  add_subdirectory(${backend})
endforeach()
