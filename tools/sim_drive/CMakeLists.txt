obms_executable(sim-drive SOURCES main.cpp DEPS obms_hal_sim obms_sim CLI11::CLI11)
