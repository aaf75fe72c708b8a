# The store's replay decoding under libFuzzer: one samples row as a damaged
# database can hold it (any type in any column) through
# store::codec::read_sample, and the recorded robot description through
# store::robot_from_json (what a replay presents as its body); see
# tools/README.md, "Fuzz targets".
#   cmake --build build-fuzz --target fuzz_store
#   build-fuzz/bin/fuzz_store -dict=tools/fuzz_store/store.dict SCRATCH tools/fuzz_store/corpus
obms_fuzz_target(fuzz_store
  SOURCES fuzz_store.cpp
  INSTRUMENT ${PROJECT_SOURCE_DIR}/store/codec.cpp ${PROJECT_SOURCE_DIR}/store/robot_json.cpp
  DEPS obms_store obms_hal obms_common
  REPLAY_DEPS obms_store
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
