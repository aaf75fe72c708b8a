obms_test(test_hal_serial
  SOURCES test_codec.cpp test_messages.cpp test_link.cpp
  DEPS obms_hal_serial obms_board_firmware)
