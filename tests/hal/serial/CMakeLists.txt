obms_test(test_hal_serial
  SOURCES test_codec.cpp test_messages.cpp test_link.cpp
  DEPS obms_hal_serial obms_board_firmware THREADED)

# End to end against the board-emu process over real ptys (real time, a few
# seconds per test).
obms_test(test_hal_serial_e2e
  SOURCES test_e2e_pty.cpp
  DEPS obms_hal_boards
  LABELS e2e THREADED)
add_dependencies(test_hal_serial_e2e board-emu)

# The fuzz corpus as a regression test (tools/fuzz_board).
add_test(NAME fuzz_board_corpus_replay
  COMMAND fuzz-board-replay ${PROJECT_SOURCE_DIR}/tools/fuzz_board/corpus)
