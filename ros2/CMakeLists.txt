# ROS 2 over DDS (ros2/README.md). The messages (hand-written CDR of the ROS 2
# types) need no DDS and are always built: obms-store's ros2 MCAP profile
# uses them too. The publisher is Fast DDS when OBMS_ROS2 is on and the
# Debian packages are there, else a stub that refuses [ros2] enabled.
obms_library(obms_ros2_msgs
  SOURCES messages.cpp
  DEPS obms_proto obms_hal)

if(OBMS_ROS2)
  find_package(fastrtps QUIET)
  find_package(fastcdr QUIET)
endif()
if(OBMS_ROS2 AND fastrtps_FOUND AND fastcdr_FOUND)
  obms_library(obms_ros2 SOURCES publisher_fastdds.cpp DEPS obms_ros2_msgs obms_common)
  # Fast DDS's headers are third-party: not under our -Werror.
  target_link_libraries(obms_ros2 PRIVATE fastrtps fastcdr)
  set(OBMS_HAVE_ROS2 ON CACHE INTERNAL "Fast DDS found: obms can publish ROS 2 topics")
  message(STATUS "ROS 2 over DDS: Fast DDS ${fastrtps_VERSION}")
else()
  obms_library(obms_ros2 SOURCES publisher_none.cpp DEPS obms_ros2_msgs obms_common)
  set(OBMS_HAVE_ROS2 OFF CACHE INTERNAL "Fast DDS found: obms can publish ROS 2 topics")
  if(OBMS_ROS2)
    message(STATUS "ROS 2 over DDS: off (libfastrtps-dev or libfastcdr-dev not found)")
  endif()
endif()
