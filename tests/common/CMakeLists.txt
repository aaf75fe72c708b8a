obms_test(test_common SOURCES test_clock.cpp test_result.cpp DEPS obms_common)
