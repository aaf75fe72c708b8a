obms_test(test_hal_fake SOURCES test_lifecycle.cpp DEPS obms_hal)
