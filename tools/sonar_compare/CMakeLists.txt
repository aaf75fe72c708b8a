# sonar-compare: simulated sonar readings along a wall-following loop against
# the real SCITOS-G5 wall-following data set (issue 34).
obms_executable(sonar-compare SOURCES main.cpp DEPS obms_sim CLI11::CLI11)
