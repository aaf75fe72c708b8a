# The world file loader (sim::parse_world, etc/worlds/README.md) under
# libFuzzer; see tools/README.md, "Fuzz targets".
#   cmake -S . -B build-fuzz -G Ninja -DOBMS_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++-14
#   cmake --build build-fuzz --target fuzz_world
#   build-fuzz/bin/fuzz_world -dict=tools/fuzz_world/world.dict SCRATCH tools/fuzz_world/corpus
obms_fuzz_target(fuzz_world
  SOURCES fuzz_world.cpp
  INSTRUMENT ${PROJECT_SOURCE_DIR}/sim/world.cpp ${PROJECT_SOURCE_DIR}/sim/geometry.cpp
  DEPS obms_common nlohmann_json::nlohmann_json
  REPLAY_DEPS obms_sim
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
