obms_test(test_hal_sim SOURCES test_sim_robot.cpp test_config.cpp DEPS obms_hal_sim obms_hal_config)
# obms's odometry with compass fusion on the simulated robot near magnetic disturbance zones (issue 34).
obms_test(test_sim_compass_zones SOURCES test_compass_zones.cpp DEPS obms_daemon obms_hal_sim obms_sim)
