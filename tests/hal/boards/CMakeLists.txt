obms_test(test_hal_boards
  SOURCES test_factory.cpp test_board_robot.cpp test_health_watch.cpp
  DEPS obms_hal_boards obms_board_firmware)

# Own binary: it links tests/support's counting global operator new.
obms_test(test_hal_boards_alloc
  SOURCES test_no_alloc.cpp
  DEPS obms_hal_boards obms_board_firmware obms_test_alloc_counter)
