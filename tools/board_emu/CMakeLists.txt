# Board emulators: the firmware logic (a library the tests use too) and the
# board-emu program speaking the protocol on a pty.
obms_library(obms_board_firmware
  SOURCES firmware.cpp
  DEPS obms_hal_serial obms_hal_i2c)
