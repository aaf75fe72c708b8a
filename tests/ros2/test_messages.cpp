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


TEST(Ros2Messages, BatteryStateHasRosSignsNaNForUnmeasuredAndOnlyWithTheFact) {
  proto::Telemetry t;
  proto::BatteryInfo b;
  b.level = "ok";
  b.voltage_v = 25.5;
  b.current_a = 3.25;  // discharging
  b.charge = 0.75;
  t.battery = b;
  Facts f;
  const auto without = tick_messages(t, f, 0);
  EXPECT_TRUE(std::none_of(without.begin(), without.end(), [](const Message& m) { return m.topic == "/battery_state"; }))
      << "no /battery_state unless Facts::battery";
  f.battery = true;
  const auto msgs = tick_messages(t, f, 0);
  const auto it = std::find_if(msgs.begin(), msgs.end(), [](const Message& m) { return m.topic == "/battery_state"; });
  ASSERT_NE(it, msgs.end());
  const std::string& c = it->cdr;
  // header (stamp 8, "base_link" 4 + 10), pad to 4, seven float32, four
  // uint8 (status, health, technology, present), two empty sequences, two
  // empty strings (4 + 1 each, the second aligned to 4).
  ASSERT_EQ(c.size(), 4u + 8 + 4 + 10 + 2 + 28 + 4 + 8 + 5 + 3 + 5);
  EXPECT_EQ(c.substr(16, 10), "base_link\x00"s);
  EXPECT_FLOAT_EQ(f32_at(c, 28), 25.5f) << "voltage";
  EXPECT_TRUE(std::isnan(f32_at(c, 32))) << "temperature not measured";
  EXPECT_FLOAT_EQ(f32_at(c, 36), -3.25f) << "current: negative while discharging";
  EXPECT_TRUE(std::isnan(f32_at(c, 40))) << "charge [A h] unknown";
  EXPECT_FLOAT_EQ(f32_at(c, 52), 0.75f) << "percentage";
  EXPECT_EQ(c[56], 2) << "DISCHARGING";
  EXPECT_EQ(c[57], 1) << "GOOD";
  EXPECT_EQ(c[59], 1) << "present";
  EXPECT_EQ(u32_at(c, 60), 0u);
  EXPECT_EQ(u32_at(c, 64), 0u);
  EXPECT_EQ(u32_at(c, 68), 1u) << "location: empty string";
  EXPECT_EQ(u32_at(c, 76), 1u) << "serial_number: empty string";
}

TEST(Ros2Messages, CompressedImageIsFormatThenTheJpegBytesUnaligned) {
  const std::string jpeg = "\xff\xd8" "xyz" "\xff\xd9"s;
  const std::string c = compressed_image_cdr(jpeg, 0);
  // header (8, "camera" 4 + 7), pad 1, "jpeg" (4 + 5), pad 3, count, bytes.
  ASSERT_EQ(c.size(), 4u + 8 + 11 + 1 + 9 + 3 + 4 + jpeg.size());
  EXPECT_EQ(c.substr(16, 7), "camera\x00"s);
  EXPECT_EQ(c.substr(28, 5), "jpeg\x00"s);
  EXPECT_EQ(u32_at(c, 36), jpeg.size());
  EXPECT_EQ(c.substr(40), jpeg);
}

TEST(Ros2Messages, CameraInfoCarriesThePinholeInKAndP) {
  const std::string c = camera_info_cdr(CameraFacts{320, 240, 277.0, 276.0, 160.0, 120.0}, 0);
  // header 8 + "camera" 11, pad 1: height at 24, width at 28, "plumb_bob"
  // (4 + 10) at 32, pad to 4 -> d's count at 48, d (5 doubles) at 52 (8-aligned counted after the
  // encapsulation header).
  EXPECT_EQ(u32_at(c, 24), 240u);
  EXPECT_EQ(u32_at(c, 28), 320u);
  EXPECT_EQ(c.substr(36, 10), "plumb_bob\x00"s);
  EXPECT_EQ(u32_at(c, 48), 5u);
  const std::size_t k = 52 + 5 * 8;
  EXPECT_EQ(f64_at(c, k), 277.0);
  EXPECT_EQ(f64_at(c, k + 2 * 8), 160.0);
  EXPECT_EQ(f64_at(c, k + 4 * 8), 276.0);
  EXPECT_EQ(f64_at(c, k + 5 * 8), 120.0);
  const std::size_t p = k + 18 * 8;
  EXPECT_EQ(f64_at(c, p + 2 * 8), 160.0);
  EXPECT_EQ(f64_at(c, p + 3 * 8), 0.0) << "P's Tx: a monocular camera";
  EXPECT_EQ(c.size(), p + 12 * 8 + 2 * 4 + 4 * 4 + 1);
}

TEST(Ros2Messages, ParticipantEntitiesInfoIsGidsAsCharArraysAndTheNode) {
  Gid part{}, w1{}, r1{};
  part[0] = 1;
  w1[0] = 2;
  r1[23] = 3;
  const std::string c = participant_entities_info_cdr(part, {NodeEntities{"/", "obms", {r1}, {w1}}});
  // gid (24), node count, "/" (4 + 2), pad 2, "obms" (4 + 5), pad 3,
  // readers (count + 24), writers (count + 24).
  ASSERT_EQ(c.size(), 4u + 24 + 4 + 6 + 2 + 9 + 3 + 28 + 28);
  EXPECT_EQ(c[4], 1);
  EXPECT_EQ(u32_at(c, 28), 1u);
  EXPECT_EQ(c.substr(36, 2), "/\x00"s);
  EXPECT_EQ(c.substr(44, 5), "obms\x00"s);
  EXPECT_EQ(u32_at(c, 52), 1u);
  EXPECT_EQ(c[56 + 23], 3);
  EXPECT_EQ(u32_at(c, 80), 1u);
  EXPECT_EQ(c[84], 2);
  EXPECT_NE(msg_definition("rmw_dds_common/msg/ParticipantEntitiesInfo").find("MSG: rmw_dds_common/NodeEntitiesInfo"),
            std::string::npos);
}

TEST(Ros2Messages, BatteryAndCameraTopicsOnlyWithTheirFacts) {
  Facts f;
  auto has = [](const std::vector<Topic>& ts, std::string_view name) {
    return std::any_of(ts.begin(), ts.end(), [&](const Topic& t) { return t.name == name; });
  };
  EXPECT_FALSE(has(topics(f), "/battery_state"));
  EXPECT_FALSE(has(topics(f), "/camera/image_raw/compressed"));
  f.battery = true;
  f.camera = CameraFacts{320, 240, 1, 1, 160, 120};
  const auto ts = topics(f);
  EXPECT_TRUE(has(ts, "/battery_state"));
  const auto img = std::find_if(ts.begin(), ts.end(), [](const Topic& t) { return t.name == "/camera/image_raw/compressed"; });
  ASSERT_NE(img, ts.end());
  EXPECT_EQ(img->type, "sensor_msgs/msg/CompressedImage");
  EXPECT_EQ(img->qos, Qos::sensor_data);
  EXPECT_TRUE(has(ts, "/camera/camera_info"));
  for (const auto& t : ts) EXPECT_FALSE(msg_definition(t.type).empty()) << t.type;
}

}  // namespace
}  // namespace ros2
