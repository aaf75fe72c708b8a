# Board emulators: the firmware logic (a library the tests use too) and the
# board-emu program speaking the protocol on a pty.
obms_library(obms_board_firmware
  SOURCES firmware.cpp emulator.cpp
  DEPS obms_hal_serial obms_hal_i2c)

obms_executable(board-emu
  SOURCES main.cpp
  DEPS obms_board_firmware obms_sim CLI11::CLI11)
target_compile_definitions(board-emu PRIVATE OBMS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
