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

#include <cstdint>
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

/// The static facts the messages need.
struct Facts {
  hal::RobotDescription robot;
  /// A world frame is known (a simulated world: telemetry carries `truth`),
  /// so /tf also carries world -> odom.
  bool world_known = false;
};

/// "/odom" -> "rt/odom": the DDS topic name ROS 2 gives a ROS topic.
[[nodiscard]] std::string dds_topic(std::string_view ros_topic);
/// "nav_msgs/msg/Odometry" -> "nav_msgs::msg::dds_::Odometry_".
[[nodiscard]] std::string dds_type(std::string_view ros_type);

/// Every topic, in a fixed order: /odom, /tf, /tf_static, /joint_states,
/// /sonar/sonar_<i> per sonar, /bumpers, /compass (when the robot has one),
/// /obms/mode, /obms/learner_out.
[[nodiscard]] std::vector<Topic> topics(const Facts& facts);

/// The sonar's frame and its topic (i counts from 0 in description order).
[[nodiscard]] std::string sonar_frame(std::size_t i);
[[nodiscard]] std::string sonar_topic(std::size_t i);

/// The messages of one tick, stamped `unix_ns` (Unix time of the tick):
/// odom and tf once a pose exists (tf also world -> odom when a world is
/// known and the tick has a truth), joint_states, each sonar, bumpers,
/// compass, learner_out when evaluated. The mode is not among them: it is
/// latched, published by mode_message() when it changes.
[[nodiscard]] std::vector<Message> tick_messages(const proto::Telemetry& t, const Facts& facts, std::int64_t unix_ns);

/// /tf_static: base_link -> sonar_<i>, one transform per sonar.
[[nodiscard]] Message static_tf_message(const Facts& facts, std::int64_t unix_ns);

/// /obms/mode: std_msgs/String with the mode's wire name.
[[nodiscard]] Message mode_message(std::string_view mode);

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
