# Project-wide helpers: warnings for our own code, the Asio fix-up, tests.

# Warnings are errors on our own code only (third-party headers come in as SYSTEM).
add_library(obms_warnings INTERFACE)
target_compile_options(obms_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
  -Wcast-align -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough -Werror)

# Boost 1.74's Asio uses std::exchange without including <utility> under
# C++20 with g++ 12, so every target using Asio gets it force-included.
add_library(obms_asio INTERFACE)
target_link_libraries(obms_asio INTERFACE Boost::headers Threads::Threads)
target_compile_options(obms_asio INTERFACE -include utility)
target_compile_definitions(obms_asio INTERFACE BOOST_ASIO_NO_DEPRECATED)

# obms_library(NAME SOURCES... [DEPS ...]): a layer library rooted at the repo
# so headers are included as "layer/file.hpp".
function(obms_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE obms_warnings)
endfunction()

# obms_executable(NAME SOURCES... [DEPS ...]): lands in build/bin. Every
# program links obms_version for its --version (common/version.hpp).
function(obms_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} obms_version obms_warnings)
endfunction()

# obms_test(NAME SOURCES... [DEPS ...] [LABELS ...] [THREADED]): one GoogleTest
# binary, each TEST registered with CTest at test time (no run during the build).
# THREADED marks a suite that exercises the product's threads (the daemon, the
# store writer, the serial board link, the protocol client): its tests get the
# label "threaded" and its binary joins the target threaded_tests, so the
# ThreadSanitizer stage of CI builds and runs exactly those
# (cmake --build --target threaded_tests; ctest -L threaded).
include(GoogleTest)
add_custom_target(threaded_tests)
function(obms_test name)
  cmake_parse_arguments(ARG "THREADED" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(ARG_THREADED)
    list(APPEND ARG_LABELS threaded)
    add_dependencies(threaded_tests ${name})
  endif()
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock obms_warnings)
  target_compile_definitions(${name} PRIVATE
    OBMS_SOURCE_DIR="${PROJECT_SOURCE_DIR}" OBMS_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()
