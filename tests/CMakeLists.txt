# Tests mirror the source folders; each folder registers its own binaries
# with obms_test() (cmake/ObmsTargets.cmake).
file(GLOB test_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(list ${test_lists})
  get_filename_component(dir ${list} DIRECTORY)
  add_subdirectory(${dir})
endforeach()
