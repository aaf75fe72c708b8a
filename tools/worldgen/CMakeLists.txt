# worldgen (issue 11): seeded families of checked worlds. The generator is a
# library (the tests call it directly) and build/bin/worldgen.
obms_library(obms_worldgen
  SOURCES path.cpp families.cpp check.cpp worldgen.cpp
  DEPS obms_sim nlohmann_json::nlohmann_json)

obms_executable(worldgen SOURCES main.cpp DEPS obms_worldgen CLI11::CLI11)
