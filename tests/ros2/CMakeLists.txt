# ROS 2 over DDS (ros2/README.md): the messages' bytes (no network), and the
# interop test with Cyclone DDS (cyclonedds-dev, cyclonedds-tools' idlc),
# which reads obms's topics with types compiled from ros2_types.idl.
obms_test(test_ros2_messages SOURCES test_messages.cpp DEPS obms_ros2_msgs)

find_package(CycloneDDS QUIET)
if(OBMS_HAVE_ROS2 AND CycloneDDS_FOUND)
  enable_language(C)
  idlc_generate(TARGET obms_test_ros2_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/ros2_types.idl DEFAULT_EXTENSIBILITY final)
  # idlc's C output, compiled on its own: it is generated code, not under
  # the project's C++ warnings.
  add_library(obms_test_ros2_types STATIC)
  target_link_libraries(obms_test_ros2_types PRIVATE obms_test_ros2_idl PUBLIC CycloneDDS::ddsc)
  target_include_directories(obms_test_ros2_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  # Not THREADED: the sanitizer stages would run two uninstrumented DDS
  # stacks (their threads invisible to TSan) and build them for nothing.
  obms_test(test_ros2_cyclone SOURCES test_cyclone_interop.cpp
            DEPS obms_daemon obms_proto obms_test_ros2_types PkgConfig::TURBOJPEG LABELS interop TIMEOUT 180)
  # A subscriber that stops reading, for tools/bench_obms --ros2-stalled-reader.
  obms_executable(ros2_stalled_reader SOURCES stalled_reader.cpp DEPS obms_test_ros2_types)
elseif(OBMS_HAVE_ROS2)
  add_test(NAME Ros2CycloneInterop.missing COMMAND ${CMAKE_COMMAND} -E false)
  message(WARNING "cyclonedds-dev is not installed: the ROS 2 interop test will fail (scripts/test installs it)")
endif()
