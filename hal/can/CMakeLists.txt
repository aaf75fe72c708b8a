# SocketCAN motor drives: frame set, raw socket, the drive pair part and a
# drive emulator (for tests over a socketpair; hal/can/README.md).
obms_library(obms_hal_can
  SOURCES protocol.cpp can_socket.cpp can_drives.cpp drive_emulator.cpp
  DEPS obms_hal obms_hal_board_api Threads::Threads)
