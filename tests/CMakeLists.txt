# Tests mirror the source folders; each folder registers its own binaries
# with obms_test() (cmake/ObmsTargets.cmake).
file(GLOB test_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(list ${test_lists})
  get_filename_component(dir ${list} DIRECTORY)
  add_subdirectory(${dir})
endforeach()

# The Debian packages tested the way they are used (scripts/package-test,
# docs/deploy.md): cpack from this tree's binaries, dpkg -i, the installed
# obms driven by the installed rcss, upgrade, removal. It installs into the
# system, so it runs only as root where obms is not otherwise installed (CI);
# elsewhere it exits 77, reported as skipped. Its high COST starts it first,
# so its cpack overlaps the rest of the suite.
add_test(NAME package_test COMMAND ${PROJECT_SOURCE_DIR}/scripts/package-test ${PROJECT_BINARY_DIR})
set_tests_properties(package_test PROPERTIES LABELS package SKIP_RETURN_CODE 77 TIMEOUT 600 COST 1000)
