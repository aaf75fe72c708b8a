# The Foxglove bridge's client-frame handling (obms/net/foxglove_ops.cpp,
# proto/FOXGLOVE.md) under libFuzzer; see tools/README.md, "Fuzz targets".
#   cmake --build build-fuzz --target fuzz_foxglove
#   build-fuzz/bin/fuzz_foxglove -dict=tools/fuzz_foxglove/foxglove.dict SCRATCH tools/fuzz_foxglove/corpus
obms_fuzz_target(fuzz_foxglove
  SOURCES fuzz_foxglove.cpp
  INSTRUMENT ${PROJECT_SOURCE_DIR}/obms/net/foxglove_ops.cpp ${PROJECT_SOURCE_DIR}/obms/net/foxglove_channels.cpp
  DEPS obms_proto obms_common nlohmann_json::nlohmann_json
  REPLAY_DEPS obms_daemon
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
