# Fuzzing the board frame decoder (hal/serial/frame.cpp, messages.cpp).
#   libFuzzer build:  cmake -B build-fuzz -DOBMS_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-14
#                     cmake --build build-fuzz --target fuzz-board
#                     build-fuzz/bin/fuzz-board tools/fuzz_board/corpus -max_total_time=60
#   replay build (any compiler, run by ctest): fuzz-board-replay <corpus dirs/files>
obms_executable(fuzz-board-replay
  SOURCES ${PROJECT_SOURCE_DIR}/tools/fuzz_common/replay_main.cpp fuzz_decoder.cpp
  DEPS obms_hal_serial_codec)

if(OBMS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OBMS_FUZZ=ON needs clang++ (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # The decoder sources are compiled into the target so they carry the
  # fuzzer's coverage instrumentation.
  obms_executable(fuzz-board
    SOURCES fuzz_decoder.cpp ${PROJECT_SOURCE_DIR}/hal/serial/frame.cpp ${PROJECT_SOURCE_DIR}/hal/serial/messages.cpp
    DEPS Boost::headers)
  target_compile_options(fuzz-board PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz-board PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
