# The model file decoder (learn::model_from_string, learn/README.md "Model
# file format") under libFuzzer; see tools/README.md, "Fuzz targets".
#   cmake --build build-fuzz --target fuzz_model
#   build-fuzz/bin/fuzz_model -dict=tools/fuzz_model/model.dict SCRATCH tools/fuzz_model/corpus
obms_fuzz_target(fuzz_model
  SOURCES fuzz_model.cpp
  INSTRUMENT ${PROJECT_SOURCE_DIR}/learn/model.cpp ${PROJECT_SOURCE_DIR}/learn/ran.cpp
             ${PROJECT_SOURCE_DIR}/learn/normalization.cpp
  DEPS obms_common Eigen3::Eigen nlohmann_json::nlohmann_json
  REPLAY_DEPS obms_learn
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
if(OBMS_FUZZ)
  # As obms_learn: the README fixes the floating-point evaluation order.
  target_compile_options(fuzz_model PRIVATE -ffp-contract=off)
endif()
