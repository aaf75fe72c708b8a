# One folder per tool, each with its own CMakeLists.txt.
# obms_fuzz_target(), shared by the file-format fuzz targets.
include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz_common/fuzz.cmake)
file(GLOB tool_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(list ${tool_lists})
  get_filename_component(tool ${list} DIRECTORY)
  add_subdirectory(${tool})
endforeach()
