#pragma once
// What the Foxglove bridge publishes (proto/FOXGLOVE.md): the channels, their
// JSON Schemas, and the JSON message of each channel built from one tick's
// telemetry. Pure functions of their arguments, so the live bridge and a
// future MCAP export write the same messages, and tests can check them
// without a socket.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hal/robot.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"
#include "sim/world.hpp"

namespace obms::foxglove {

/// The channel ids the bridge advertises (stable: clients may cache them).
enum class Channel : std::uint32_t {
  telemetry = 1,  ///< /obms/telemetry: the TCP telemetry object (PROTOCOL.md section 8)
  sonar = 2,      ///< /obms/sonar: ranges with their mounting angles
  pose = 3,       ///< /obms/pose: foxglove.PoseInFrame, odometry in frame "odom"
  truth = 4,      ///< /obms/truth: foxglove.PoseInFrame, ground truth in frame "world" (simulated only)
  tf = 5,         ///< /tf: foxglove.FrameTransform odom -> base_link
  scene = 6,      ///< /obms/scene: foxglove.SceneUpdate (robot, sonar cones, the world's walls and circles)
  log = 7,        ///< /obms/log: foxglove.Log, one per event
  learner = 8,    ///< /obms/learner: units, outputs, learning flag
  battery = 9,    ///< /obms/battery: obms.BatteryState (the telemetry battery object, ROS-like names)
  sonar_scan = 15,  ///< /obms/sonar_scan: foxglove.LaserScan in base_link (evenly spaced sonars only; the bridge has 16 id slots)
  camera = 10,    ///< /obms/camera: foxglove.CompressedImage (JPEG), not per tick: one per captured frame
  camera_calibration = 11,  ///< /obms/camera_calibration: foxglove.CameraCalibration, with each frame
};

/// The camera frame of the images: an optical frame (x right, y down, z forward).
inline constexpr const char* kCameraFrameId = "camera";

/// Where the camera sits on the robot ([camera] mount_*): base_link ->
/// camera in /tf.
struct CameraMount {
  double x_m = 0.2, y_m = 0.0, z_m = 0.5;  ///< [m] in base_link (x forward, y left, z up)
  double yaw_deg = 0.0;    ///< [deg] counter-clockwise from forward
  double pitch_deg = 0.0;  ///< [deg] positive looks down
};

/// What a camera's messages need ([camera] enabled and the camera opened).
struct CameraFacts {
  std::uint32_t width = 0;   ///< [px]
  std::uint32_t height = 0;  ///< [px]
  double fx_px = 0.0, fy_px = 0.0, cx_px = 0.0, cy_px = 0.0;  ///< the pinhole (hal::CameraIntrinsics)
  std::optional<CameraMount> mount;  ///< its pose on the robot (live: [camera] mount_*); none: no base_link -> camera in /tf
};

/// The rotation base_link -> the camera's optical frame (x right, y down,
/// z along the view) of `mount`, as a quaternion {x, y, z, w}.
[[nodiscard]] std::array<double, 4> camera_rotation(const CameraMount& mount) noexcept;

/// One advertised channel.
struct ChannelSpec {
  Channel id;
  std::string topic;
  std::string schema_name;
  std::string schema;  ///< JSON Schema text (schemaEncoding "jsonschema")
};

/// The static facts the messages need.
struct BridgeFacts {
  hal::RobotDescription robot;
  std::optional<sim::World> world;  ///< the simulated world, if any
  /// [ns] Unix time of the control clock's zero: message timestamps and log
  /// times are wall-clock time (proto/FOXGLOVE.md, "Time"); the control
  /// clock stays in the payload (/obms/telemetry `t`). 0 = control clock.
  std::int64_t unix_ns_at_zero = 0;
  std::optional<CameraFacts> camera;  ///< the camera, if one is running
};

/// The channels for these facts (truth only with a simulated world).
[[nodiscard]] std::vector<ChannelSpec> channels(const BridgeFacts& facts);

/// Control-clock seconds -> nanoseconds (the message log time).
[[nodiscard]] std::uint64_t to_ns(double t_s) noexcept;

/// foxglove.Time {sec, nsec}.
[[nodiscard]] proto::Json time_json(double t_s);

/// The log time and timestamp [ns] of control-clock time t_s: Unix time
/// with facts.unix_ns_at_zero set.
[[nodiscard]] std::uint64_t log_time_ns(double t_s, const BridgeFacts& facts) noexcept;

/// The message of `channel` for one tick, or null when the tick has nothing
/// for it (no pose yet; truth when not simulated). `with_world`: the scene
/// also carries the world entity (sent once a second and on subscription).
[[nodiscard]] proto::Json tick_message(Channel channel, const proto::Telemetry& t, const BridgeFacts& facts,
                                       bool with_world);

/// foxglove.CompressedImage of one JPEG frame taken at `t_s` (stamped in
/// Unix time with `unix_ns_at_zero`, as BridgeFacts's).
[[nodiscard]] proto::Json camera_message(double t_s, const std::string& jpeg, std::int64_t unix_ns_at_zero = 0);
/// foxglove.CameraCalibration of `camera` at `t_s` (no distortion).
[[nodiscard]] proto::Json calibration_message(double t_s, const CameraFacts& camera, std::int64_t unix_ns_at_zero = 0);
/// Standard base64 (RFC 4648, with padding): JSON's bytes fields.
[[nodiscard]] std::string base64(const std::string& bytes);

/// foxglove.Log for one protocol event (a `{"type":"event",...}` object).
/// `unix_ns_at_zero` as BridgeFacts's.
[[nodiscard]] proto::Json log_message(const proto::Json& event, double t_s, std::int64_t unix_ns_at_zero = 0);

}  // namespace obms::foxglove
