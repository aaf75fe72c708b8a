# build/bin/bench_store: Store insert rate next to raw sqlite3, offer() latency, replay read rate.
if(OBMS_BENCHMARKS)
  obms_executable(bench_store SOURCES main.cpp DEPS obms_store_replay obms_store obms_common obms_campaign_support CLI11::CLI11)
endif()
