# obms_fuzz_target(NAME SOURCES <target.cpp> INSTRUMENT <product sources...>
#                  DEPS <libs...> CORPUS <dir>)
# The shared shape of the file-format fuzz targets (tools/README.md, "Fuzz
# targets"):
#  - <NAME>-replay, always built (any compiler): the target over the corpus
#    without libFuzzer, registered as the ctest <NAME>_corpus_replay;
#  - with OBMS_FUZZ=ON (clang only) <NAME>, the libFuzzer binary. The product
#    sources under test are compiled into it (INSTRUMENT) rather than linked
#    from their library, so they carry the coverage instrumentation that
#    guides libFuzzer; DEPS supply everything else.
function(obms_fuzz_target name)
  cmake_parse_arguments(ARG "" "CORPUS" "SOURCES;INSTRUMENT;DEPS;REPLAY_DEPS" ${ARGN})
  obms_executable(${name}-replay
    SOURCES ${ARG_SOURCES} ${PROJECT_SOURCE_DIR}/tools/fuzz_common/replay_main.cpp
    DEPS ${ARG_REPLAY_DEPS})
  add_test(NAME ${name}_corpus_replay COMMAND ${name}-replay ${ARG_CORPUS})
  if(OBMS_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      message(FATAL_ERROR "OBMS_FUZZ=ON needs clang++ (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++-14")
    endif()
    # OBMS_FUZZ_ASAN=OFF drops AddressSanitizer, for long runs, which it makes
    # about 2.5 times faster: UBSan, the oracles, and libFuzzer's timeout, rss
    # and malloc limits stay, but out-of-bounds accesses, use-after-free and
    # leaks go undetected. CI keeps the default, ON.
    if(OBMS_FUZZ_ASAN)
      set(sanitizers fuzzer,address,undefined)
    else()
      set(sanitizers fuzzer,undefined)
    endif()
    obms_executable(${name} SOURCES ${ARG_SOURCES} ${ARG_INSTRUMENT} DEPS ${ARG_DEPS})
    target_compile_options(${name} PRIVATE -fsanitize=${sanitizers} -fno-sanitize-recover=undefined)
    target_link_options(${name} PRIVATE -fsanitize=${sanitizers})
  endif()
endfunction()
