obms_test(test_learn
  SOURCES test_ran.cpp test_model.cpp
  DEPS obms_learn)
