# The experiment runner (issue 7): the virtual operator, the trial judge and
# the runner as a library (tests use it), and build/bin/experiment.
obms_library(obms_experiment
  SOURCES route_track.cpp virtual_operator.cpp trial_judge.cpp daemon_process.cpp experiment.cpp
  DEPS obms_sim obms_proto obms_rcss_input obms_store nlohmann_json::nlohmann_json)

obms_executable(experiment SOURCES main.cpp DEPS obms_experiment CLI11::CLI11)
