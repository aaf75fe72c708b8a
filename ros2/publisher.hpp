#pragma once
// obms as a ROS 2 node over DDS (ros2/README.md): publishes each tick's
// telemetry as ROS 2 topics with Fast DDS, and (opt-in) takes /cmd_vel.
//
// The watchers' thread hands it telemetry with on_tick(), which only copies
// it into a small bounded queue (the oldest tick goes first when the DDS
// side is behind) and wakes the publisher's own thread; serialisation and
// every DDS call happen there. A stalled DDS network therefore delays
// neither the control loop nor the other watchers.
//
// No Fast DDS header is included here: the DDS types live in
// publisher_fastdds.cpp, so that a build without Fast DDS (OBMS_ROS2=OFF)
// compiles the same callers against publisher_none.cpp.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "proto/messages.hpp"
#include "ros2/messages.hpp"

namespace ros2 {

/// [ros2] as the publisher needs it.
struct PublisherOptions {
  int domain_id = 0;                    ///< DDS domain (ROS_DOMAIN_ID), 0..232
  std::vector<std::string> interfaces;  ///< IPv4 addresses DDS may use; empty = every interface
  std::size_t queue_ticks = 4;          ///< ticks queued for the DDS thread before the oldest is lost
  /// Subscribe to /cmd_vel and hand each Twist to this callback (on the DDS
  /// thread); empty = no subscription.
  std::function<void(const Twist&)> on_cmd_vel;
  /// How many DDS readers now match the image writer (Fast DDS's
  /// publication-matched callback, on a Fast DDS thread): a matched
  /// subscription of /camera/image_raw/compressed is a viewer of the
  /// camera, as a Foxglove subscription of /obms/camera is. Only with
  /// Facts::camera.
  std::function<void(std::size_t)> on_camera_demand;
  /// ROS 2 node name and namespace announced on ros_discovery_info.
  std::string node_name = "obms";
  std::string node_namespace = "/";
};

class Publisher {
 public:
  /// Creates the participant, the topics and writers, and starts the thread.
  /// `unix_ns_at_zero`: Unix time [ns] of the control clock's zero, so that
  /// stamps are wall-clock time. Errors ("ros2") name what failed.
  static common::Result<std::unique_ptr<Publisher>> create(PublisherOptions options, Facts facts,
                                                           std::int64_t unix_ns_at_zero);
  virtual ~Publisher() = default;
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  /// One tick's telemetry (any thread; never waits for DDS).
  virtual void on_tick(const proto::Telemetry& t) = 0;
  /// One camera frame (any thread; never waits for DDS): `capture_t_s` is
  /// the control-clock time it shows, `jpeg` a JFIF image. Only the newest
  /// frame waits for the DDS thread; an older one not yet written is lost.
  virtual void on_camera_frame(double capture_t_s, std::shared_ptr<const std::string> jpeg) = 0;
  /// Ticks lost because the DDS thread was behind.
  [[nodiscard]] virtual std::uint64_t dropped_ticks() const = 0;
  /// Messages written so far (all topics).
  [[nodiscard]] virtual std::uint64_t written() const = 0;

 protected:
  Publisher() = default;
};

/// Whether this build has a DDS implementation (OBMS_ROS2).
[[nodiscard]] bool available() noexcept;

}  // namespace ros2
