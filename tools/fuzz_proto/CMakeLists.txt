# The protocol decoder fuzzer. -DOBMS_FUZZ=ON with CMAKE_CXX_COMPILER=clang++-14
# builds the libFuzzer binary (build/bin/fuzz_proto CORPUS_DIR); the replay
# binary (build/bin/fuzz_proto_replay FILES...) is always built and runs the
# seed corpus in the test suite.
obms_executable(fuzz_proto_replay SOURCES fuzz_proto.cpp ${PROJECT_SOURCE_DIR}/tools/fuzz_common/replay_main.cpp DEPS obms_proto)
if(OBMS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OBMS_FUZZ=ON needs clang++ (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # The decoder's sources are compiled into the target, not linked from
  # obms_proto, so they carry the fuzzer's coverage instrumentation (linked
  # from the plain library, libFuzzer would see only this file's branches).
  obms_executable(fuzz_proto
    SOURCES fuzz_proto.cpp ${PROJECT_SOURCE_DIR}/proto/codec.cpp ${PROJECT_SOURCE_DIR}/proto/messages.cpp
    DEPS obms_common nlohmann_json::nlohmann_json)
  target_compile_options(fuzz_proto PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(fuzz_proto PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
add_test(NAME fuzz_proto_seed_corpus COMMAND sh -c "$<TARGET_FILE:fuzz_proto_replay> ${CMAKE_CURRENT_SOURCE_DIR}/corpus/*")
