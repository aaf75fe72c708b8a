# The sensory-motor database (issue 6): schema, writer thread, readers,
# paced replay, CSV export. SCHEMA.md documents the file format.
obms_library(obms_store
  SOURCES sqlite.cpp schema.cpp codec.cpp store.cpp reader.cpp replay.cpp robot_json.cpp csv.cpp
  DEPS obms_hal obms_common SQLite::SQLite3 spdlog::spdlog nlohmann_json::nlohmann_json Threads::Threads)

# Retraining needs the learner; kept apart so obms_store itself depends only
# on the HAL types.
obms_library(obms_store_retrain
  SOURCES retrain.cpp
  DEPS obms_store obms_learn)
