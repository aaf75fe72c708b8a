# bench-odometry: drift of the odometry against the simulator's truth (issue 13).
if(OBMS_BENCHMARKS)
  obms_executable(bench-odometry SOURCES main.cpp DEPS obms_daemon obms_hal_sim obms_sim CLI11::CLI11)
endif()
