obms_library(obms_common
  SOURCES clock.cpp logging.cpp toml_reader.cpp private_file.cpp text.cpp
  DEPS spdlog::spdlog nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus Threads::Threads)
