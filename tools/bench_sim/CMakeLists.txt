# bench-sim: simulated seconds per wall-clock second (Google Benchmark).
if(OBMS_BENCHMARKS)
  obms_executable(bench-sim SOURCES bench_sim.cpp DEPS obms_hal_sim obms_sim benchmark::benchmark)
  target_compile_definitions(bench-sim PRIVATE OBMS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
