obms_test(test_hal_i2c SOURCES test_i2c.cpp DEPS obms_hal_i2c obms_hal_boards obms_sim)
