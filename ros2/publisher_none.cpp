// The build without Fast DDS (OBMS_ROS2=OFF or libfastrtps-dev missing):
// [ros2] enabled is then a start-up error that says so.
#include "ros2/publisher.hpp"

namespace ros2 {

bool available() noexcept { return false; }

common::Result<std::unique_ptr<Publisher>> Publisher::create(PublisherOptions, Facts, std::int64_t) {
  return common::fail("ros2", "[ros2] enabled, but this obms was built without Fast DDS (cmake -DOBMS_ROS2=ON, "
                              "with libfastrtps-dev and libfastcdr-dev installed)");
}

}  // namespace ros2
