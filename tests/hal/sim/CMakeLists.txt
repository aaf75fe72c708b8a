obms_test(test_hal_sim SOURCES test_sim_robot.cpp test_config.cpp DEPS obms_hal_sim obms_hal_config)
