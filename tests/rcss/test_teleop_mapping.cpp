// The stick-to-wheels mapping with worked-out numbers. Geometry of the
// paper's robot: wheel radius r = 0.08 m, wheel base b = 0.40 m.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "rcss/teleop_mapping.hpp"

namespace {

using rcss::StickState;
using rcss::TeleopConfig;
using rcss::TeleopMapping;

TeleopConfig config(double deadzone = 0.0, double expo = 0.0) {
  TeleopConfig c;
  c.geometry = {0.08, 0.40};
  c.limits = {0.5, 1.5, 8.0};
  c.shaping = {deadzone, expo};
  return c;
}

TEST(TeleopMapping, NoDeadmanMeansZero) {
  const TeleopMapping m(config());
  const auto w = m.map({1.0, 1.0, false});
  EXPECT_TRUE(w.is_zero());
}

TEST(TeleopMapping, FullForwardGivesMaxLinearOnBothWheels) {
  // v = 1.0 * 0.5 m/s; each wheel 0.5 / 0.08 = 6.25 rad/s (below 8).
  const TeleopMapping m(config());
  const auto w = m.map({1.0, 0.0, true});
  EXPECT_DOUBLE_EQ(w.left_rad_s, 6.25);
  EXPECT_DOUBLE_EQ(w.right_rad_s, 6.25);
}

TEST(TeleopMapping, TurnInPlaceLeftIsCounterClockwise) {
  // stick 0.5 left: w = 0.75 rad/s; wheels -/+ w*b/2/r = 0.75*0.2/0.08 = 1.875.
  const TeleopMapping m(config());
  const auto w = m.map({0.0, 0.5, true});
  EXPECT_DOUBLE_EQ(w.left_rad_s, -1.875);
  EXPECT_DOUBLE_EQ(w.right_rad_s, 1.875);
}

TEST(TeleopMapping, DeadzoneIsRescaledSoOutputIsContinuous) {
  // d = 0.1: 0.1 -> 0, 0.55 -> (0.55-0.1)/0.9 = 0.5, 1 -> 1, just past the
  // edge -> just above 0.
  const TeleopMapping m(config(0.1));
  EXPECT_DOUBLE_EQ(m.shape(0.05), 0.0);
  EXPECT_DOUBLE_EQ(m.shape(0.1), 0.0);
  EXPECT_NEAR(m.shape(0.55), 0.5, 1e-12);
  EXPECT_NEAR(m.shape(-0.55), -0.5, 1e-12);
  EXPECT_DOUBLE_EQ(m.shape(1.0), 1.0);
  EXPECT_LT(m.shape(0.1001), 0.0002);
  EXPECT_GT(m.shape(0.1001), 0.0);
}

TEST(TeleopMapping, ExpoSoftensTheCentreAndKeepsTheEnds) {
  // e = 0.5: y = 0.5 x + 0.5 x^3; x = 0.5 -> 0.25 + 0.0625 = 0.3125.
  const TeleopMapping m(config(0.0, 0.5));
  EXPECT_DOUBLE_EQ(m.shape(0.5), 0.3125);
  EXPECT_DOUBLE_EQ(m.shape(-0.5), -0.3125);
  EXPECT_DOUBLE_EQ(m.shape(1.0), 1.0);
}

TEST(TeleopMapping, DeadzoneThenExpoCompose) {
  // d = 0.2, e = 1: s = 0.6 -> x = 0.4/0.8 = 0.5 -> y = 0.125.
  const TeleopMapping m(config(0.2, 1.0));
  EXPECT_NEAR(m.shape(0.6), 0.125, 1e-12);
}

TEST(TeleopMapping, WheelLimitScalesBothWheelsAndKeepsCurvature) {
  // Full forward + full left: v = 0.5, w = 1.5 -> left (0.5-0.3)/0.08 = 2.5,
  // right (0.5+0.3)/0.08 = 10 > 8: both scaled by 0.8 -> 2.0, 8.0.
  const TeleopMapping m(config());
  const auto w = m.map({1.0, 1.0, true});
  EXPECT_DOUBLE_EQ(w.left_rad_s, 2.0);
  EXPECT_DOUBLE_EQ(w.right_rad_s, 8.0);
  EXPECT_DOUBLE_EQ(w.right_rad_s / w.left_rad_s, 10.0 / 2.5);
}

TEST(TeleopMapping, OutOfRangeAndNanAxesAreSafe) {
  const TeleopMapping m(config());
  EXPECT_DOUBLE_EQ(m.shape(3.0), 1.0);
  EXPECT_DOUBLE_EQ(m.shape(-3.0), -1.0);
  EXPECT_DOUBLE_EQ(m.shape(std::numeric_limits<double>::quiet_NaN()), 0.0);
}

TEST(TeleopMapping, NeutralMeansInsideTheDeadzone) {
  const TeleopMapping m(config(0.1));
  EXPECT_TRUE(m.is_neutral({0.09, -0.1, true}));
  EXPECT_FALSE(m.is_neutral({0.11, 0.0, true}));
}

TEST(Kinematics, WheelsToTwistInvertsTwistToWheels) {
  const rcss::DriveGeometry g{0.08, 0.40};
  const auto w = rcss::twist_to_wheels({0.3, -0.7}, g);
  // left = (0.3 + 0.14)/0.08 = 5.5, right = (0.3 - 0.14)/0.08 = 2.0
  EXPECT_NEAR(w.left_rad_s, 5.5, 1e-12);
  EXPECT_NEAR(w.right_rad_s, 2.0, 1e-12);
  const auto t = rcss::wheels_to_twist(w, g);
  EXPECT_NEAR(t.linear_m_s, 0.3, 1e-12);
  EXPECT_NEAR(t.angular_rad_s, -0.7, 1e-12);
}

TEST(Validate, NamesTheBadField) {
  auto c = config();
  c.shaping.deadzone = 1.0;
  auto r = rcss::validate(c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("deadzone = 1"), std::string::npos);
  c = config();
  c.geometry.wheel_radius_m = 0.0;
  r = rcss::validate(c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("wheel_radius_m"), std::string::npos);
  EXPECT_TRUE(rcss::validate(config()).ok());
}

}  // namespace
