obms_test(test_sim
  SOURCES test_geometry.cpp test_world.cpp test_dynamics.cpp test_sensors.cpp test_route.cpp
  DEPS obms_sim)
