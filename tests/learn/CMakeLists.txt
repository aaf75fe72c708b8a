obms_test(test_learn
  SOURCES test_ran.cpp test_model.cpp test_normalization.cpp test_teach.cpp test_kernel.cpp
  DEPS obms_learn)
# test_teach.cpp computes the golden stream's targets itself: same rounding as learn/.
set_source_files_properties(test_teach.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# Own binary: it links tests/support's counting global operator new.
obms_test(test_learn_no_alloc
  SOURCES test_no_alloc.cpp
  DEPS obms_learn obms_test_alloc_counter)
# Runs build/bin/ran as a user would.
obms_test(test_ran_cli
  SOURCES test_ran_cli.cpp
  DEPS obms_learn nlohmann_json::nlohmann_json)
add_dependencies(test_ran_cli ran)
