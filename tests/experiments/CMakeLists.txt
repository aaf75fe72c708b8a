# Experiment runner (issue 7): the operator, judge and route geometry on
# synthetic paths (pure, fast), and the whole experiment against the real
# obms binary over TCP (small: corridor, a few demos and trials).
obms_test(test_experiment_units
  SOURCES test_route_track.cpp test_virtual_operator.cpp test_trial_judge.cpp test_experiment_config.cpp
  # obms_daemon: the generated obms.toml is parsed by obms's own reader.
  DEPS obms_experiment obms_daemon)

obms_test(test_experiment_e2e
  SOURCES test_experiment_e2e.cpp
  DEPS obms_experiment
  TIMEOUT 300)
# The end-to-end test starts the real daemon (and the experiment binary for
# the paper preset's row): build them first.
add_dependencies(test_experiment_e2e obms experiment)
# The stop at the goal taught (issue 28): the real daemon, person-like operator.
obms_test(test_experiment_stop
  SOURCES test_experiment_stop.cpp
  DEPS obms_experiment
  TIMEOUT 300)
add_dependencies(test_experiment_stop obms)
