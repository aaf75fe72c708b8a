// The ROS 2 messages' bytes (ros2/messages.hpp) against the CDR layout a
// ROS 2 node puts on the wire, worked out by hand from the .msg definitions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "ros2/messages.hpp"

namespace ros2 {
namespace {

using namespace std::string_literals;

std::uint32_t u32_at(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
float f32_at(const std::string& b, std::size_t at) {
  float v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}
double f64_at(const std::string& b, std::size_t at) {
  double v = 0;
  std::memcpy(&v, b.data() + at, 8);
  return v;
}

TEST(Ros2Messages, NamesFollowTheRos2Conventions) {
  EXPECT_EQ(dds_topic("/odom"), "rt/odom");
  EXPECT_EQ(dds_topic("/sonar/sonar_2"), "rt/sonar/sonar_2");
  EXPECT_EQ(dds_type("nav_msgs/msg/Odometry"), "nav_msgs::msg::dds_::Odometry_");
  EXPECT_EQ(dds_type("tf2_msgs/msg/TFMessage"), "tf2_msgs::msg::dds_::TFMessage_");
}

TEST(Ros2Messages, StringIsLengthWithNulThenBytesAfterTheEncapsulationHeader) {
  EXPECT_EQ(mode_message("idle").cdr, "\x00\x01\x00\x00\x05\x00\x00\x00idle\x00"s);
}

TEST(Ros2Messages, RangeAlignsItsFloatsAfterTheRadiationType) {
  Facts f;
  proto::Telemetry t;
  t.sonar_m = {1.5, 2.0, 0.4, 3.0, 1.0, 1.0, 1.0};
  const std::int64_t stamp = 1767225600LL * 1000000000 + 250;
  const auto msgs = tick_messages(t, f, stamp);
  const auto it = std::find_if(msgs.begin(), msgs.end(), [](const Message& m) { return m.topic == "/sonar/sonar_2"; });
  ASSERT_NE(it, msgs.end());
  const std::string& b = it->cdr;
  // header: sec, nanosec, frame_id "sonar_2" (4 + 8 bytes); then uint8 and
  // four float32 aligned to 4 (offsets counted after the 4-byte header).
  ASSERT_EQ(b.size(), 4u + 4 + 4 + 4 + 8 + 1 + 3 + 16);
  EXPECT_EQ(u32_at(b, 4), 1767225600u);
  EXPECT_EQ(u32_at(b, 8), 250u);
  EXPECT_EQ(b.substr(16, 8), "sonar_2\x00"s);
  EXPECT_EQ(b[24], 0) << "ULTRASOUND";
  EXPECT_FLOAT_EQ(f32_at(b, 28), static_cast<float>(30.0 * 3.14159265358979 / 180.0)) << "field of view: twice 15 degrees";
  EXPECT_FLOAT_EQ(f32_at(b, 32), 0.10f);
  EXPECT_FLOAT_EQ(f32_at(b, 36), 3.00f);
  EXPECT_FLOAT_EQ(f32_at(b, 40), 0.4f);
}

TEST(Ros2Messages, OdometryAlignsDoublesToEightAndCarriesTheTwistOfTheWheels) {
  Facts f;
  proto::Telemetry t;
  t.pose = proto::PlanarPose{1.25, -0.5, 90.0};
  t.wheel_meas_rad_s = {2.0, 4.0};
  const auto msgs = tick_messages(t, f, 0);
  ASSERT_EQ(msgs.front().topic, "/odom");
  const std::string& b = msgs.front().cdr;
  // After the 4-byte header: stamp 8, "odom" 4+5 -> 17, pad to 20,
  // "base_link" 4+10 -> 34, pad to 40 for the first double.
  constexpr std::size_t kPose = 4 + 40;
  EXPECT_EQ(b.substr(4 + 12, 5), "odom\x00"s);
  EXPECT_EQ(b.substr(4 + 24, 10), "base_link\x00"s);
  EXPECT_EQ(f64_at(b, kPose), 1.25);
  EXPECT_EQ(f64_at(b, kPose + 8), -0.5);
  EXPECT_NEAR(f64_at(b, kPose + 40), std::sqrt(0.5), 1e-15) << "quaternion z of a quarter turn";
  constexpr std::size_t kTwist = kPose + 56 + 36 * 8;
  EXPECT_DOUBLE_EQ(f64_at(b, kTwist), f.robot.wheel_radius_m * 3.0) << "linear.x";
  EXPECT_DOUBLE_EQ(f64_at(b, kTwist + 40), f.robot.wheel_radius_m * 2.0 / f.robot.wheel_base_m) << "angular.z";
  EXPECT_EQ(b.size(), kTwist + 48 + 36 * 8);
}

TEST(Ros2Messages, TfCarriesWorldToOdomOnlyWithAWorldAndATruth) {
  Facts f;
  proto::Telemetry t;
  t.pose = proto::PlanarPose{1.0, 0.0, 0.0};
  t.truth = proto::PlanarPose{3.0, 2.0, 0.0};
  auto tf_count = [&](const Facts& facts) {
    for (const Message& m : tick_messages(t, facts, 0)) {
      if (m.topic == "/tf") return u32_at(m.cdr, 4);
    }
    return 0u;
  };
  EXPECT_EQ(tf_count(f), 1u);
  f.world_known = true;
  EXPECT_EQ(tf_count(f), 2u);
}

TEST(Ros2Messages, DefinitionsListEveryUsedTypeOnceAfterItsOwnText) {
  const std::string d = msg_definition("nav_msgs/msg/Odometry");
  EXPECT_EQ(d.rfind("std_msgs/Header header\n", 0), 0u);
  for (const char* used : {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Pose", "geometry_msgs/Point",
                           "geometry_msgs/Quaternion", "geometry_msgs/Twist", "geometry_msgs/Vector3",
                           "geometry_msgs/PoseWithCovariance", "geometry_msgs/TwistWithCovariance"}) {
    const std::string line = "\nMSG: "s + used + "\n";
    const auto first = d.find(line);
    EXPECT_NE(first, std::string::npos) << used;
    EXPECT_EQ(d.find(line, first + 1), std::string::npos) << used << " twice";
  }
  EXPECT_TRUE(msg_definition("no_pkg/msg/Nothing").empty());
}

TEST(Ros2Messages, TwistDecodesAndBadBytesSayWhy) {
  std::string b = "\x00\x01\x00\x00"s;
  for (double v : {0.5, 0.0, 0.0, 0.0, 0.0, -1.0}) b.append(reinterpret_cast<const char*>(&v), 8);
  Twist t;
  std::string error;
  ASSERT_TRUE(decode_twist(b, t, error)) << error;
  EXPECT_EQ(t.linear_x, 0.5);
  EXPECT_EQ(t.angular_z, -1.0);
  EXPECT_FALSE(decode_twist(b.substr(0, 30), t, error));
  EXPECT_NE(error.find("ends inside a float64"), std::string::npos) << error;
  EXPECT_FALSE(decode_twist("\x00\x07\x00\x00"s + b.substr(4), t, error));
  EXPECT_NE(error.find("not CDR"), std::string::npos) << error;
}

}  // namespace
}  // namespace ros2
