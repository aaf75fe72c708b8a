# battery-endurance: the simulated robot driving its world's route back and
# forth until the [power] critical level, on the simulated clock (issue 30).
obms_executable(battery-endurance SOURCES main.cpp DEPS obms_daemon obms_hal_sim obms_sim CLI11::CLI11)
