# Tests mirror the source folders; each folder registers its own binaries
# with obms_test() (cmake/ObmsTargets.cmake).
foreach(dir common hal sim learn proto obms store rcss tools experiments)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
