# The BoardPart interface (header only) and the composite BoardRobot with its
# config factory make_board_robot().
add_library(obms_hal_board_api INTERFACE)
target_include_directories(obms_hal_board_api INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(obms_hal_board_api INTERFACE obms_hal)

obms_library(obms_hal_boards
  SOURCES board_robot.cpp factory.cpp i2c_sensors.cpp
  DEPS obms_common obms_hal obms_hal_board_api obms_hal_serial obms_hal_can obms_hal_i2c obms_sim tomlplusplus::tomlplusplus Threads::Threads)
