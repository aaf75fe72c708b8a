# bench_obms: jitter, command latency and CPU of the daemon under monitor load,
# optionally while large models are saved (--save-units) to a slow disk
# (LD_PRELOAD the slow_fsync shim).
if(OBMS_BENCHMARKS)
  obms_executable(bench_obms SOURCES bench_obms.cpp DEPS obms_daemon obms_proto obms_campaign_support CLI11::CLI11)
  add_library(obms_slow_fsync SHARED slow_fsync.cpp)
  target_link_libraries(obms_slow_fsync PRIVATE ${CMAKE_DL_LIBS})
  # The shim casts dlsym's result to a function pointer, which is its job.
  target_compile_options(obms_slow_fsync PRIVATE -Wno-old-style-cast)
endif()
