obms_executable(sim-probe SOURCES main.cpp DEPS obms_hal_sim obms_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
