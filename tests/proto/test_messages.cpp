#include <gtest/gtest.h>

#include "proto/messages.hpp"

namespace {

proto::Telemetry sample() {
  proto::Telemetry t;
  t.t_s = 12.35;
  t.tick = 247;
  t.mode = "teleop";
  t.learning = true;
  t.sonar_m = {3.0, 2.1, 1.4};
  t.heading_deg = -12.5;
  t.caster_deg = 1.0;
  t.wheel_cmd_rad_s = {2.0, 2.4};
  t.wheel_meas_rad_s = {1.98, 2.37};
  t.operator_cmd_rad_s = std::array<double, 2>{2.0, 2.4};
  t.bumpers = 5;
  t.seq = 1042;
  t.units = 35;
  t.operator_info = proto::OperatorInfo{3, "rcss"};
  t.truth = proto::TruthPose{1.2, -0.35, -12.0};
  t.dropped = 2;
  return t;
}

TEST(Telemetry, RoundTripsThroughTheWireFormat) {
  const auto t = sample();
  const auto line = proto::encode(proto::to_json(t));
  auto m = proto::decode(line.substr(0, line.size() - 1));
  ASSERT_TRUE(m);
  EXPECT_EQ(m->type, "telemetry");
  auto back = proto::telemetry_from_json(m->body);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
}

TEST(Telemetry, NullsAndAbsentTruthDecode) {
  auto t = sample();
  t.operator_info.reset();
  t.truth.reset();
  t.seq.reset();
  t.fault = "motor board silent";
  const auto j = proto::to_json(t);
  EXPECT_TRUE(j["operator"].is_null());
  EXPECT_FALSE(j.contains("truth"));
  EXPECT_EQ(*proto::telemetry_from_json(j), t);
}

TEST(Telemetry, MissingFieldIsNamed) {
  auto j = proto::to_json(sample());
  j.erase("wheel_cmd_rad_s");
  const auto r = proto::telemetry_from_json(j);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("wheel_cmd_rad_s"), std::string::npos);
}

TEST(Welcome, DecodesTypedFields) {
  const auto j = proto::Json::parse(R"({"type":"welcome","version":1,"server":"obms/0.1.0","client_id":3,
    "role":"control","lease":true,"control_rate_hz":20.0,"clock":"lockstep","hal":"sim","simulated":true,
    "deadman_s":0.5,"robot":{"sonar_count":7,"wheel_radius_m":0.08,"wheel_base_m":0.4},
    "limits":{"max_wheel_speed_rad_s":6.0}})");
  auto w = proto::welcome_from_json(j);
  ASSERT_TRUE(w) << w.error().message;
  EXPECT_EQ(w->role, proto::Role::control);
  EXPECT_TRUE(w->lease);
  EXPECT_EQ(w->sonar_count, 7u);
  EXPECT_DOUBLE_EQ(w->max_wheel_speed_rad_s, 6.0);
  EXPECT_EQ(w->clock, "lockstep");
}

}  // namespace
