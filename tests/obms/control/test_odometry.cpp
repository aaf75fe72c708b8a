// The odometry estimator (obms/control/odometry.hpp, issue 13): encoder
// integration, the compass complementary filter, reset and the refusal of
// impossible encoder jumps. Frames are built by hand: no clock, no robot.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "obms/control/odometry.hpp"

namespace obms {
namespace {

constexpr double kPi = std::numbers::pi;

hal::RobotDescription robot(bool compass = true) {
  hal::RobotDescription d;
  d.wheel_radius_m = 0.08;
  d.wheel_base_m = 0.40;
  d.encoder_ticks_per_rev = 2048;
  d.max_wheel_speed_rad_s = 8.0;
  d.has_compass = compass;
  return d;
}

OdometryOptions encoders_only() {
  OdometryOptions o;
  o.fuse_compass = false;
  return o;
}

// A frame at `t_s` with cumulative encoder counts and a compass reading.
hal::SensorFrame frame(double t_s, std::int64_t left, std::int64_t right, double compass_deg = 0.0) {
  hal::SensorFrame f;
  f.t = common::from_seconds(t_s);
  f.encoder_ticks = {left, right};
  f.compass_heading_deg = compass_deg;
  return f;
}

// Encoder counts for `metres` of wheel travel.
std::int64_t ticks_for(double metres) { return std::llround(metres / (2.0 * kPi * 0.08) * 2048.0); }

TEST(Odometry, FirstFrameOnlySetsTheReference) {
  Odometry odo(robot(), encoders_only());
  EXPECT_FALSE(odo.started());
  odo.update(frame(0.0, 123456, -98765));  // whatever the board counted before obms started
  EXPECT_TRUE(odo.started());
  EXPECT_EQ(odo.pose().x_m, 0.0);
  EXPECT_EQ(odo.pose().y_m, 0.0);
  EXPECT_EQ(odo.distance_m(), 0.0);
}

TEST(Odometry, EqualCountsDriveStraightAlongTheHeading) {
  Odometry odo(robot(), encoders_only());
  odo.update(frame(0.0, 0, 0));
  // 1 m in 20 steps of 0.05 s (1 m/s: within the 8 rad/s x 0.08 m limit).
  const std::int64_t step = ticks_for(0.05);
  for (int i = 1; i <= 20; ++i) odo.update(frame(0.05 * i, step * i, step * i));
  const double expected_m = 20.0 * static_cast<double>(step) * 2.0 * kPi * 0.08 / 2048.0;
  EXPECT_NEAR(odo.pose().x_m, expected_m, 1e-9);
  EXPECT_NEAR(odo.pose().y_m, 0.0, 1e-12);
  EXPECT_NEAR(odo.pose().heading_rad, 0.0, 1e-12);
  EXPECT_NEAR(odo.distance_m(), expected_m, 1e-9);
}

TEST(Odometry, OppositeCountsTurnOnTheSpot) {
  Odometry odo(robot(), encoders_only());
  odo.update(frame(0.0, 0, 0));
  // A quarter turn: each wheel travels a quarter of the circle of diameter
  // wheel_base (0.25 * pi * 0.40 m).
  const double wheel_m = 0.25 * kPi * 0.40;
  const std::int64_t n = ticks_for(wheel_m);
  for (int i = 1; i <= 10; ++i) odo.update(frame(0.1 * i, -n * i / 10, n * i / 10));
  const double turned = 2.0 * (static_cast<double>(n) * 2.0 * kPi * 0.08 / 2048.0) / 0.40;
  EXPECT_NEAR(odo.pose().heading_rad, turned, 1e-9);
  EXPECT_NEAR(turned, kPi / 2.0, 0.002);
  EXPECT_NEAR(odo.pose().x_m, 0.0, 1e-9);
  EXPECT_NEAR(odo.pose().y_m, 0.0, 1e-9);
  EXPECT_NEAR(odo.distance_m(), 0.0, 1e-9);  // the mid-point did not move
}

TEST(Odometry, AnArcEndsWhereTheCircleSays) {
  Odometry odo(robot(), encoders_only());
  odo.update(frame(0.0, 0, 0));
  // Right wheel on a circle of radius 1.2 m, left on 0.8 m: the centre on
  // 1.0 m. Half a circle in 100 steps.
  const double half_turn_rad = kPi;
  std::int64_t l = 0;
  std::int64_t r = 0;
  for (int i = 1; i <= 100; ++i) {
    l = ticks_for(0.8 * half_turn_rad * i / 100.0);
    r = ticks_for(1.2 * half_turn_rad * i / 100.0);
    odo.update(frame(0.1 * i, l, r));
  }
  // Half a circle of radius 1 around (0, 1): ends at (0, 2) facing -x.
  EXPECT_NEAR(odo.pose().x_m, 0.0, 0.002);
  EXPECT_NEAR(odo.pose().y_m, 2.0, 0.002);
  EXPECT_NEAR(std::abs(odo.pose().heading_rad), kPi, 0.002);
}

TEST(Odometry, ACountJumpNoWheelCouldMakeIsNotIntegrated) {
  Odometry odo(robot(), encoders_only());
  odo.update(frame(0.0, 0, 0));
  odo.update(frame(0.05, 10, 10));
  const double x_before = odo.pose().x_m;
  // 100000 counts in 50 ms: 300 rev/s, a board reset, not motion.
  odo.update(frame(0.10, 100010, 10));
  EXPECT_EQ(odo.rejected_steps(), 1u);
  EXPECT_EQ(odo.pose().x_m, x_before);
  // The reference moved on: the next plausible step counts from there.
  odo.update(frame(0.15, 100020, 20));
  EXPECT_EQ(odo.rejected_steps(), 1u);
  EXPECT_GT(odo.pose().x_m, x_before);
}

TEST(Odometry, ResetSetsThePoseAndAddsOnlyLaterMotion) {
  Odometry odo(robot(), encoders_only());
  odo.update(frame(0.0, 0, 0));
  odo.update(frame(0.05, 100, 100));
  odo.reset({2.0, -1.0, kPi / 2.0});
  EXPECT_EQ(odo.pose().x_m, 2.0);
  EXPECT_EQ(odo.pose().y_m, -1.0);
  const std::int64_t step = ticks_for(0.05);
  odo.update(frame(0.10, 100 + step, 100 + step));  // 5 cm forward, now along +y
  EXPECT_NEAR(odo.pose().x_m, 2.0, 1e-9);
  EXPECT_NEAR(odo.pose().y_m, -1.0 + static_cast<double>(step) * 2.0 * kPi * 0.08 / 2048.0, 1e-9);
}

TEST(Odometry, WithTheCompassTheStartHeadingIsTheCompass) {
  Odometry odo(robot(), OdometryOptions{});
  odo.update(frame(0.0, 0, 0, 90.0));
  EXPECT_NEAR(odo.pose().heading_rad, kPi / 2.0, 1e-12);
}

TEST(Odometry, TheCompassPullsADriftedHeadingBackAtTheFiltersRate) {
  OdometryOptions o;
  o.compass_time_constant_s = 2.0;
  Odometry odo(robot(), o);
  odo.update(frame(0.0, 0, 0, 0.0));
  odo.reset({0.0, 0.0, 0.0});
  // The encoders say "no turn"; the compass says 30 deg. Each 0.05 s step
  // closes the gap by gain 0.05 / 2.05.
  const double gain = 0.05 / 2.05;
  for (int i = 1; i <= 40; ++i) odo.update(frame(0.05 * i, 0, 0, 30.0));
  const double expected_deg = 30.0 * (1.0 - std::pow(1.0 - gain, 40));
  EXPECT_NEAR(odo.pose().heading_rad * 180.0 / kPi, expected_deg, 1e-9);
}

TEST(Odometry, TheCompassCorrectionTakesTheShortWayRound) {
  Odometry odo(robot(), OdometryOptions{});
  odo.update(frame(0.0, 0, 0, 179.0));
  // Compass at -179 deg is 2 deg further counter-clockwise, not 358 deg back.
  odo.update(frame(0.05, 0, 0, -179.0));
  const double deg = odo.pose().heading_rad * 180.0 / kPi;
  EXPECT_TRUE(deg > 179.0 || deg < -179.0) << deg;
}

TEST(Odometry, ARobotWithoutACompassIgnoresTheCompassField) {
  Odometry odo(robot(/*compass=*/false), OdometryOptions{});
  odo.update(frame(0.0, 0, 0, 90.0));
  for (int i = 1; i <= 20; ++i) odo.update(frame(0.05 * i, 0, 0, 90.0));
  EXPECT_EQ(odo.pose().heading_rad, 0.0);
}

}  // namespace
}  // namespace obms
