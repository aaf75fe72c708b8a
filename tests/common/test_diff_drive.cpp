// common::diff_drive, tested the way ros2_controllers tests its odometry:
// straight line, pure rotation, a full circle back to the start, reverse,
// and a zero time step.
#include <gtest/gtest.h>

#include <numbers>

#include "common/diff_drive.hpp"

namespace {

using namespace common::diff_drive;
constexpr double kPi = std::numbers::pi;
const Geometry kGeometry{0.08, 0.40};

TEST(DiffDrive, WheelSpeedsAndTwistAreInverses) {
  const BodyTwist twist{0.3, 0.5};
  const auto w = wheel_speeds(twist, kGeometry);
  EXPECT_NEAR(w[0], (0.3 - 0.5 * 0.2) / 0.08, 1e-12);  // left is the inner wheel of a left turn
  EXPECT_NEAR(w[1], (0.3 + 0.5 * 0.2) / 0.08, 1e-12);
  const BodyTwist back = body_twist(w[0], w[1], kGeometry);
  EXPECT_NEAR(back.linear_m_s, 0.3, 1e-12);
  EXPECT_NEAR(back.angular_rad_s, 0.5, 1e-12);
}

TEST(DiffDrive, StraightLine) {
  Pose p;
  for (int i = 0; i < 100; ++i) p = integrate(p, {1.0, 0.0}, 0.01);
  EXPECT_NEAR(p.x_m, 1.0, 1e-9);
  EXPECT_NEAR(p.y_m, 0.0, 1e-12);
  EXPECT_NEAR(p.heading_rad, 0.0, 1e-12);
  // Along the heading, not along x.
  Pose q{0.0, 0.0, kPi / 2.0};
  q = integrate(q, {2.0, 0.0}, 0.5);
  EXPECT_NEAR(q.x_m, 0.0, 1e-12);
  EXPECT_NEAR(q.y_m, 1.0, 1e-12);
}

TEST(DiffDrive, PureRotationStaysInPlace) {
  const auto w = wheel_speeds({0.0, 1.0}, kGeometry);
  EXPECT_NEAR(w[0], -w[1], 1e-12);
  Pose p{1.0, 2.0, 0.0};
  for (int i = 0; i < 10; ++i) p = integrate(p, body_twist(w[0], w[1], kGeometry), 0.1);
  EXPECT_NEAR(p.x_m, 1.0, 1e-12);
  EXPECT_NEAR(p.y_m, 2.0, 1e-12);
  EXPECT_NEAR(p.heading_rad, 1.0, 1e-12);
}

TEST(DiffDrive, ArcReturnsToTheStartAfterAFullCircle) {
  // Radius 0.5 m at 0.25 m/s: a full circle takes 2 pi 0.5 / 0.25 s.
  const BodyTwist twist{0.25, 0.5};
  const double period_s = 2.0 * kPi / twist.angular_rad_s;
  Pose p;
  Pose quarter;
  constexpr int kSteps = 1000;
  for (int i = 0; i < kSteps; ++i) {
    p = integrate(p, twist, period_s / kSteps);
    if (i == kSteps / 4 - 1) quarter = p;
  }
  EXPECT_NEAR(p.x_m, 0.0, 1e-9);
  EXPECT_NEAR(p.y_m, 0.0, 1e-9);
  EXPECT_NEAR(p.heading_rad, 0.0, 1e-9);
  // A quarter of the way round: at (r, r) facing +y, exactly (the arc is exact).
  EXPECT_NEAR(quarter.x_m, 0.5, 1e-9);
  EXPECT_NEAR(quarter.y_m, 0.5, 1e-9);
  EXPECT_NEAR(quarter.heading_rad, kPi / 2.0, 1e-9);
  // One big step lands on the same circle as many small ones.
  const Pose one = integrate(Pose{}, twist, period_s / 4.0);
  EXPECT_NEAR(one.x_m, quarter.x_m, 1e-12);
  EXPECT_NEAR(one.y_m, quarter.y_m, 1e-12);
}

TEST(DiffDrive, ReverseUndoesForward) {
  const BodyTwist forward{0.4, -0.3};
  Pose p{0.2, -0.1, 0.7};
  const Pose start = p;
  for (int i = 0; i < 50; ++i) p = integrate(p, forward, 0.02);
  EXPECT_GT(std::abs(p.x_m - start.x_m) + std::abs(p.y_m - start.y_m), 0.1);
  for (int i = 0; i < 50; ++i) p = integrate(p, {-forward.linear_m_s, -forward.angular_rad_s}, 0.02);
  EXPECT_NEAR(p.x_m, start.x_m, 1e-12);
  EXPECT_NEAR(p.y_m, start.y_m, 1e-12);
  EXPECT_NEAR(p.heading_rad, start.heading_rad, 1e-12);
  // Backwards along the heading.
  const Pose back = integrate(Pose{}, {-1.0, 0.0}, 1.0);
  EXPECT_NEAR(back.x_m, -1.0, 1e-12);
}

TEST(DiffDrive, ZeroTimeStepLeavesThePose) {
  const Pose p{1.0, -2.0, 0.3};
  const Pose q = integrate(p, {5.0, 3.0}, 0.0);
  EXPECT_EQ(q.x_m, p.x_m);
  EXPECT_EQ(q.y_m, p.y_m);
  EXPECT_NEAR(q.heading_rad, p.heading_rad, 1e-15);
}

TEST(DiffDrive, HeadingWrapsIntoMinusPiPi) {
  const Pose p = integrate(Pose{0.0, 0.0, 3.0}, {0.0, 1.0}, 0.5);
  EXPECT_NEAR(p.heading_rad, 3.5 - 2.0 * kPi, 1e-12);
}

TEST(DiffDrive, WheelIncrementsGiveTheArc) {
  // Both wheels turn 1 rad: straight ahead by one wheel radius.
  const Pose p = integrate_wheels(Pose{}, 1.0, 1.0, kGeometry);
  EXPECT_NEAR(p.x_m, 0.08, 1e-12);
  EXPECT_NEAR(p.heading_rad, 0.0, 1e-12);
}

}  // namespace
