#pragma once
// What obms says in ROS 2 (ros2/README.md): the topics, their ROS 2 types
// and QoS, and each message as ROS 2 puts it on the wire: CDR (XCDR1,
// little-endian) with its 4-byte encapsulation header, exactly the bytes a
// ROS 2 node's rmw hands to DDS and rosbag2 keeps in an MCAP file.
//
// Written by hand from the ROS 2 message definitions (Humble), because
// Debian ships no rosidl and no fastddsgen; pure functions of their
// arguments, with no DDS in sight, so the live publisher (ros2/publisher)
// and obms-store's ros2 MCAP profile write the same bytes, and tests check
// them without a network.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hal/robot.hpp"
#include "proto/messages.hpp"

namespace ros2 {

/// The QoS profiles ROS 2 uses for each kind of data (rmw's presets).
enum class Qos : std::uint8_t {
  sensor_data,  ///< rclcpp::SensorDataQoS: best effort, volatile, keep last 5
  reliable,     ///< rclcpp::QoS(10), the default: reliable, volatile, keep last 10
  tf,           ///< tf2_ros::DynamicBroadcasterQoS: reliable, volatile, keep last 100
  latched,      ///< tf2_ros::StaticBroadcasterQoS and "latched" state: reliable, transient local, keep last 1
};

/// One topic obms publishes.
struct Topic {
  std::string name;  ///< ROS name, e.g. "/odom"
  std::string type;  ///< ROS type, e.g. "nav_msgs/msg/Odometry"
  Qos qos = Qos::reliable;
};

/// One serialised message on a topic.
struct Message {
  std::string topic;  ///< ROS name
  std::string cdr;    ///< encapsulation header + CDR body
};

/// The camera's picture size and pinhole (hal::CameraIntrinsics), for
/// sensor_msgs/CameraInfo.
struct CameraFacts {
  std::uint32_t width = 0;   ///< [px]
  std::uint32_t height = 0;  ///< [px]
  double fx_px = 0.0, fy_px = 0.0, cx_px = 0.0, cy_px = 0.0;
};

/// The static facts the messages need.
struct Facts {
  hal::RobotDescription robot;
  /// A world frame is known (a simulated world: telemetry carries `truth`),
  /// so /tf also carries world -> odom.
  bool world_known = false;
  /// /battery_state is a topic, and a tick with telemetry `battery` gives a
  /// sensor_msgs/BatteryState. Off by default so that a caller whose data
  /// has no battery (obms-store's export of an older store) lists no empty
  /// topic.
  bool battery = false;
  /// The camera opened: /camera/image_raw/compressed and
  /// /camera/camera_info are topics (camera_messages()).
  std::optional<CameraFacts> camera;
};

/// "/odom" -> "rt/odom": the DDS topic name ROS 2 gives a ROS topic.
[[nodiscard]] std::string dds_topic(std::string_view ros_topic);
/// "nav_msgs/msg/Odometry" -> "nav_msgs::msg::dds_::Odometry_".
[[nodiscard]] std::string dds_type(std::string_view ros_type);

/// Every topic, in a fixed order: /odom, /tf, /tf_static, /joint_states,
/// /sonar/sonar_<i> per sonar, /bumpers, /compass (when the robot has one),
/// /obms/mode, /obms/learner_out, then /battery_state (Facts::battery) and
/// /camera/image_raw/compressed, /camera/camera_info (Facts::camera).
[[nodiscard]] std::vector<Topic> topics(const Facts& facts);

/// The sonar's frame and its topic (i counts from 0 in description order).
[[nodiscard]] std::string sonar_frame(std::size_t i);
[[nodiscard]] std::string sonar_topic(std::size_t i);

/// The messages of one tick, stamped `unix_ns` (Unix time of the tick):
/// odom and tf once a pose exists (tf also world -> odom when a world is
/// known and the tick has a truth), joint_states, each sonar, bumpers,
/// compass, learner_out when evaluated, battery_state when Facts::battery
/// and the tick has `battery`. The mode is not among them: it is
/// latched, published by mode_message() when it changes.
[[nodiscard]] std::vector<Message> tick_messages(const proto::Telemetry& t, const Facts& facts, std::int64_t unix_ns);

/// /tf_static: base_link -> sonar_<i>, one transform per sonar.
[[nodiscard]] Message static_tf_message(const Facts& facts, std::int64_t unix_ns);

/// /obms/mode: std_msgs/String with the mode's wire name.
[[nodiscard]] Message mode_message(std::string_view mode);

/// sensor_msgs/BatteryState of telemetry's battery object, frame
/// `base_link` (ros2/README.md, "Battery"): voltage, temperature, current
/// (ROS sign: negative while discharging, so minus telemetry's
/// `current_a`), percentage = `charge` (0..1); a value the robot does not
/// measure, and charge/capacity [A h] (not in telemetry), are NaN as the
/// message asks. Status from the current's sign, health GOOD for level
/// "ok", UNSPEC_FAILURE for "fault", UNKNOWN otherwise; technology UNKNOWN.
[[nodiscard]] std::string battery_state_cdr(const proto::BatteryInfo& b, std::int64_t unix_ns);
inline constexpr std::string_view kBatteryTopic = "/battery_state";

/// The camera's topics (image_transport's names for a camera "camera").
inline constexpr std::string_view kImageTopic = "/camera/image_raw/compressed";
inline constexpr std::string_view kCameraInfoTopic = "/camera/camera_info";
/// The camera's frame: an optical frame (x right, y down, z forward), as
/// proto/FOXGLOVE.md's /obms/camera.
inline constexpr std::string_view kCameraFrame = "camera";
/// One camera frame: sensor_msgs/CompressedImage (format "jpeg", `jpeg` a
/// JFIF image) and the sensor_msgs/CameraInfo that goes with it (plumb_bob,
/// no distortion, K and P from the pinhole, R identity), both stamped
/// `unix_ns` (the Unix time of the frame's capture).
[[nodiscard]] std::string compressed_image_cdr(std::string_view jpeg, std::int64_t unix_ns);
[[nodiscard]] std::string camera_info_cdr(const CameraFacts& camera, std::int64_t unix_ns);

/// rmw_dds_common/msg/Gid as ROS 2 Humble has it: char[24]; rmw_fastrtps
/// puts the entity's 16-byte DDS GUID (prefix, entity id) first, zeros after.
using Gid = std::array<std::uint8_t, 24>;
/// The DDS topic (no "rt/" prefix: not a ROS topic) and type of the ROS 2
/// graph, which `ros2 node list` reads.
inline constexpr std::string_view kDiscoveryTopic = "ros_discovery_info";
inline constexpr std::string_view kDiscoveryType = "rmw_dds_common/msg/ParticipantEntitiesInfo";
/// One node of a participant, for ros_discovery_info.
struct NodeEntities {
  std::string node_namespace;  ///< e.g. "/"
  std::string node_name;       ///< e.g. "obms"
  std::vector<Gid> readers;    ///< the node's subscriptions' DDS readers
  std::vector<Gid> writers;    ///< the node's publishers' DDS writers
};
/// rmw_dds_common/msg/ParticipantEntitiesInfo: the participant's GID and
/// its nodes with their readers' and writers' GIDs.
[[nodiscard]] std::string participant_entities_info_cdr(const Gid& participant, const std::vector<NodeEntities>& nodes);

/// The ros2msg definition of a type as rosbag2 stores it in an MCAP schema:
/// the type's own .msg text, then each type it uses, each after a line of
/// 80 '=' and "MSG: pkg/Type" (as the fields name it).
[[nodiscard]] std::string msg_definition(std::string_view ros_type);

/// Unix time [ns] of a control-clock time, given the Unix time of the
/// control clock's zero.
[[nodiscard]] std::int64_t unix_ns_of(double t_s, std::int64_t unix_ns_at_zero) noexcept;

/// A decoded geometry_msgs/Twist (the /cmd_vel subscription); errors name
/// what is wrong with the bytes.
struct Twist {
  double linear_x = 0, linear_y = 0, linear_z = 0;
  double angular_x = 0, angular_y = 0, angular_z = 0;
};
[[nodiscard]] bool decode_twist(std::string_view cdr, Twist& out, std::string& error);

}  // namespace ros2
