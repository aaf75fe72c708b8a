# build/bin/ran: train, predict and inspect RAN models from numeric CSV.
obms_executable(ran SOURCES main.cpp DEPS obms_learn CLI11::CLI11 nlohmann_json::nlohmann_json)
