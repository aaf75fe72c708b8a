obms_test(test_hal_can SOURCES test_can.cpp DEPS obms_hal_can)
