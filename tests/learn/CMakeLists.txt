obms_test(test_learn
  SOURCES test_ran.cpp test_model.cpp test_normalization.cpp
  DEPS obms_learn)
# Own binary: it replaces the global operator new to count allocations.
obms_test(test_learn_no_alloc
  SOURCES test_no_alloc.cpp
  DEPS obms_learn)
# Runs build/bin/ran as a user would.
obms_test(test_ran_cli
  SOURCES test_ran_cli.cpp
  DEPS obms_learn nlohmann_json::nlohmann_json)
add_dependencies(test_ran_cli ran)
