cmake_minimum_required(VERSION 3.25)
project(obms VERSION 0.1.0 DESCRIPTION "Teach-by-driving robot platform (OBMS/RCSS)" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

# RelWithDebInfo keeps line tables only (-g1): backtraces, perf and gdb's
# "where" still name file and line, and the build, the longest part of CI on
# 2 cores, skips most of the debug-info work. For full debug information
# build Debug, or pass -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG".
if(CMAKE_CXX_FLAGS_RELWITHDEBINFO STREQUAL "-O2 -g -DNDEBUG")
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG")
endif()

# Every executable lands in build/bin, libraries in build/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

option(OBMS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# ThreadSanitizer cannot be combined with ASan in one binary, hence a separate
# option and a separate build tree (CI: build-tsan, the threaded suites only).
option(OBMS_SANITIZE_THREAD "Build with ThreadSanitizer" OFF)
option(OBMS_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
# The file-format fuzz targets (tools/fuzz_common/fuzz.cmake) with ASan (ON,
# what CI builds) or with UBSan only (OFF): about 2.5 times the executions
# per second, for long runs (tools/README.md, "Fuzz targets").
option(OBMS_FUZZ_ASAN "File-format fuzz targets with AddressSanitizer (OFF: fuzzer+UBSan only)" ON)
option(OBMS_BENCHMARKS "Build the Google Benchmark tools" ON)
# ROS 2 topics over Fast DDS (ros2/README.md); without libfastrtps-dev the
# build goes on and [ros2] enabled is refused at start-up.
option(OBMS_ROS2 "Publish ROS 2 topics over Fast DDS (needs libfastrtps-dev, libfastcdr-dev)" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Boost 1.74 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)  # the camera's JPEG (obms/camera)

include(cmake/ObmsTargets.cmake)

if(OBMS_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # g++ 12's flow analysis under the sanitizers reports false
  # maybe-uninitialized warnings inside libstdc++ (std::function in <regex>).
  # It also flags the tests' counting replacements of global operator new
  # (malloc/free inside them) as mismatched new/delete.
  add_compile_options(-Wno-maybe-uninitialized -Wno-mismatched-new-delete)
  add_link_options(-fsanitize=address,undefined)
endif()

if(OBMS_SANITIZE_THREAD)
  if(OBMS_SANITIZE)
    message(FATAL_ERROR "OBMS_SANITIZE_THREAD and OBMS_SANITIZE are mutually exclusive: "
                        "TSan and ASan cannot share a process; use two build trees")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  # Same false maybe-uninitialized warnings in libstdc++ as under ASan.
  # -Wtsan: g++ warns that TSan does not model std::atomic_thread_fence, which
  # Boost.Asio's fenced_block puts around every handler. Our code uses no
  # fences; Asio hands handlers between threads under its scheduler mutex,
  # which TSan does see, so the fence adds nothing TSan needs to know.
  add_compile_options(-Wno-maybe-uninitialized -Wno-tsan)
  add_link_options(-fsanitize=thread)
endif()

enable_testing()

# Layers, bottom up (DESIGN.md): arrows only point down this list.
foreach(layer common sim learn hal store proto ros2 obms rcss tools etc tests)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${layer}/CMakeLists.txt)
    add_subdirectory(${layer})
  endif()
endforeach()

include(cmake/ObmsPackage.cmake)
