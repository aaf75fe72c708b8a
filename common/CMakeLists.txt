obms_library(obms_common
  SOURCES clock.cpp logging.cpp toml_reader.cpp private_file.cpp text.cpp paths.cpp
  DEPS spdlog::spdlog nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus Threads::Threads)

# The build's version (common/version.hpp). The header is regenerated on every
# build but rewritten only when the commit changes; version.cpp alone includes
# it, and only the programs and libraries that report a version link this.
set(obms_version_dir ${CMAKE_CURRENT_BINARY_DIR}/version)
add_custom_target(obms_version_header
  COMMAND ${CMAKE_COMMAND} -DVERSION=${PROJECT_VERSION} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DOUT=${obms_version_dir}/obms_version_info.hpp -P ${PROJECT_SOURCE_DIR}/cmake/version_header.cmake
  BYPRODUCTS ${obms_version_dir}/obms_version_info.hpp
  COMMENT "" VERBATIM)
obms_library(obms_version SOURCES version.cpp)
target_include_directories(obms_version PRIVATE ${obms_version_dir})
add_dependencies(obms_version obms_version_header)
