# The store layer (DESIGN.md): the sensory-motor database between the HAL and
# the daemon. It depends on hal/ (the frame and description types) and learn/
# (retraining); obms/ and tools depend on it, and hal/ never includes it.
# SCHEMA.md documents the file format.
# MCAP chunk compression: Debian's libzstd-dev and liblz4-dev.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
obms_library(obms_store
  SOURCES sqlite.cpp schema.cpp codec.cpp store.cpp reader.cpp replay.cpp robot_json.cpp csv.cpp mcap_writer.cpp event_detail.cpp episode_report.cpp
  DEPS obms_hal obms_common Boost::headers SQLite::SQLite3 spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)
target_link_libraries(obms_store PRIVATE PkgConfig::ZSTD PkgConfig::LZ4)

# Retraining needs the learner; kept apart so obms_store itself depends only
# on the HAL types.
obms_library(obms_store_retrain
  SOURCES retrain.cpp
  DEPS obms_store obms_learn)

# A logged session played back as a hal::Robot (store::ReplayRobot).
obms_library(obms_store_replay
  SOURCES replay_robot.cpp
  DEPS obms_hal obms_store)
