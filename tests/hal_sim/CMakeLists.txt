obms_test(test_hal_sim SOURCES test_sim_robot.cpp DEPS obms_hal_sim)
