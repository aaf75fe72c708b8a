# Google Benchmark of the RAN step, predict, the irreducible kernel and EKF.
if(OBMS_BENCHMARKS)
  obms_executable(bench_learn SOURCES main.cpp DEPS obms_learn benchmark::benchmark)
  # Same floating-point rules as the library, so the kernel is comparable.
  target_compile_options(bench_learn PRIVATE -ffp-contract=off)
endif()
