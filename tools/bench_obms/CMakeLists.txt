# bench_obms: jitter, command latency and CPU of the daemon under monitor load.
if(OBMS_BENCHMARKS)
  obms_executable(bench_obms SOURCES bench_obms.cpp DEPS obms_daemon obms_proto CLI11::CLI11)
endif()
