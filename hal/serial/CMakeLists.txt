# Board protocol over serial lines: codec, termios port, board links, the MCM
# and SCM drivers (as BoardParts for hal/boards).
obms_library(obms_hal_serial
  SOURCES frame.cpp messages.cpp serial_port.cpp board_link.cpp mcm.cpp scm.cpp
  DEPS obms_hal obms_hal_board_api obms_hal_i2c Boost::headers Threads::Threads)

# The frame decoder alone (no threads, no I/O), for the fuzzer.
obms_library(obms_hal_serial_codec
  SOURCES frame.cpp messages.cpp
  DEPS Boost::headers)
