# bench-camera: the simulated camera's cost per frame (issue 30).
obms_executable(bench-camera SOURCES main.cpp DEPS obms_sim CLI11::CLI11)
