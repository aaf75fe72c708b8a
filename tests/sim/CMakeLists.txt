obms_test(test_sim
  SOURCES test_battery.cpp test_camera.cpp test_geometry.cpp test_world.cpp test_dynamics.cpp test_sensors.cpp test_route.cpp test_realism.cpp
  DEPS obms_sim)
# Runs the real sim-probe, sim-drive and sonar-compare binaries.
obms_test(test_sim_tools SOURCES test_tools.cpp DEPS nlohmann_json::nlohmann_json)
add_dependencies(test_sim_tools sim-probe sim-drive sonar-compare)
