# worldgen (tools/worldgen): the generator's geometry and families in
# process, and the real binary for the command line (errors, split, bytes).
obms_test(test_worldgen
  SOURCES test_worldgen.cpp
  DEPS obms_worldgen nlohmann_json::nlohmann_json)
add_dependencies(test_worldgen worldgen)
