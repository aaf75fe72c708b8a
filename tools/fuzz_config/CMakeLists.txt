# The obms.toml reader (obms::parse_config, etc/obms.toml) under libFuzzer;
# see tools/README.md, "Fuzz targets".
#   cmake --build build-fuzz --target fuzz_config
#   build-fuzz/bin/fuzz_config -dict=tools/fuzz_config/config.dict SCRATCH tools/fuzz_config/corpus
# obms/config.cpp lives in obms_daemon, whose other sources (server, control
# loop) the reader does not need: the target compiles the reader and the
# table readers it calls, and links only the libraries below them.
obms_fuzz_target(fuzz_config
  SOURCES fuzz_config.cpp
  INSTRUMENT ${PROJECT_SOURCE_DIR}/obms/config.cpp ${PROJECT_SOURCE_DIR}/common/toml_reader.cpp
             ${PROJECT_SOURCE_DIR}/hal/config/robot_config.cpp
  DEPS obms_hal_boards obms_hal_sim obms_sim obms_learn obms_hal obms_common tomlplusplus::tomlplusplus
  REPLAY_DEPS obms_daemon
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
