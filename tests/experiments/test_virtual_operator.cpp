// The virtual operator on synthetic routes: a unicycle integrated in the
// test (no simulator) executes exactly the wheel speeds the operator's stick
// gives through rcss's mapping, so the tests check the operator itself.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "tools/experiment/virtual_operator.hpp"

namespace experiment {
namespace {

using sim::kPi;  // a using-declaration, not a definition: the files share a unity batch
constexpr double kPeriod = 0.05;  // [s] 20 Hz

rcss::TeleopMapping mapping() { return rcss::TeleopMapping(rcss::TeleopConfig{}); }

// Moves the pose by the wheel command for one period (exact unicycle).
sim::Pose integrate(sim::Pose p, const rcss::WheelCommand& w, const rcss::DriveGeometry& g) {
  const rcss::Twist t = rcss::wheels_to_twist(w, g);
  p.heading_rad += t.angular_rad_s * kPeriod;
  p.x_m += t.linear_m_s * kPeriod * std::cos(p.heading_rad);
  p.y_m += t.linear_m_s * kPeriod * std::sin(p.heading_rad);
  return p;
}

struct Drive {
  std::vector<sim::Pose> poses;
  std::vector<rcss::StickState> sticks;
  bool finished = false;
};

Drive drive(const RouteTrack& track, OperatorOptions options, sim::Pose start, std::uint64_t seed, int max_ticks) {
  const rcss::TeleopMapping m = mapping();
  options.period_s = kPeriod;
  VirtualOperator op(track, m, options);
  op.reset(start, seed);
  Drive d;
  sim::Pose p = start;
  for (int i = 0; i < max_ticks; ++i) {
    const rcss::StickState s = op.update(p);
    d.sticks.push_back(s);
    p = integrate(p, stick_to_wheels(m, s), m.config().geometry);
    d.poses.push_back(p);
    if (op.route_s_m() >= op.finish_s_m() - 0.05) {
      d.finished = true;
      break;
    }
  }
  return d;
}

const RouteTrack kStraight({{0, 0}, {6, 0}}, 1);

TEST(VirtualOperator, ConvergesOntoAStraightRouteAndReachesItsEnd) {
  // Start 0.4 m to the left of the route, heading along it.
  const Drive d = drive(kStraight, OperatorOptions{}, {0.0, 0.4, 0.0}, 1, 2000);
  ASSERT_TRUE(d.finished);
  // After 3 m it has closed the 0.4 m offset to a few centimetres.
  double worst_late = 0.0;
  for (const auto& p : d.poses) {
    if (p.x_m > 3.0) worst_late = std::max(worst_late, std::abs(p.y_m));
  }
  EXPECT_LT(worst_late, 0.08);
  EXPECT_GT(d.poses.back().x_m, 5.5);
}

TEST(VirtualOperator, DrivesAtAboutItsCruiseSpeedOnAStraightLine) {
  OperatorOptions o;
  o.speed_variation = 0.0;
  o.stick_noise = 0.0;
  const Drive d = drive(kStraight, o, {0.0, 0.0, 0.0}, 3, 2000);
  ASSERT_TRUE(d.finished);
  // 6 m at 0.30 m/s is 20 s = 400 ticks (the robot here has no inertia).
  EXPECT_NEAR(static_cast<double>(d.poses.size()), 400.0, 12.0);
}

// finish_slowdown_m: a person slowing down as they reach the goal. Over the
// last metre the speed falls linearly to 30 % of cruise; before it, and
// with the option off, the operator drives at cruise speed to the end.
TEST(VirtualOperator, FinishSlowdownSlowsLinearlyToThirtyPercentAtTheEnd) {
  OperatorOptions o;
  o.speed_variation = 0.0;
  o.stick_noise = 0.0;
  auto speed_at = [&](const Drive& d, double x_m) {
    for (std::size_t i = 1; i < d.poses.size(); ++i) {
      if (d.poses[i].x_m >= x_m) return (d.poses[i].x_m - d.poses[i - 1].x_m) / kPeriod;
    }
    return -1.0;
  };
  const Drive through = drive(kStraight, o, {0.0, 0.0, 0.0}, 3, 4000);
  o.finish_slowdown_m = 1.0;
  const Drive slowing = drive(kStraight, o, {0.0, 0.0, 0.0}, 3, 4000);
  ASSERT_TRUE(through.finished);
  ASSERT_TRUE(slowing.finished);
  const double cruise = speed_at(through, 3.0);
  EXPECT_NEAR(cruise, 0.30, 0.02);
  EXPECT_NEAR(speed_at(through, 5.8), cruise, 0.02);     // off: no slowing at the end
  EXPECT_NEAR(speed_at(slowing, 3.0), cruise, 0.02);     // on, 3 m before the end: cruise
  EXPECT_NEAR(speed_at(slowing, 5.5), 0.5 * cruise, 0.03);  // half-way into the last metre
  EXPECT_NEAR(speed_at(slowing, 5.9), 0.3 * cruise, 0.02);  // the floor
  EXPECT_GT(slowing.poses.size(), through.poses.size());
}

TEST(VirtualOperator, FollowsATurnWithinAFewCentimetres) {
  // An L with a right-angle turn: 3 m north, then 3 m east (a right turn).
  const RouteTrack l({{0, 0}, {0, 3}, {3, 3}}, 1);
  OperatorOptions o;
  o.stick_noise = 0.0;
  const Drive d = drive(l, o, {0.0, 0.0, kPi / 2}, 5, 3000);
  ASSERT_TRUE(d.finished);
  double worst = 0.0;
  for (const auto& p : d.poses) worst = std::max(worst, l.project({p.x_m, p.y_m}, 0, l.length_m()).distance_m);
  // Pure pursuit cuts the corner by less than its lookahead (0.6 m).
  EXPECT_LT(worst, 0.3);
}

TEST(VirtualOperator, SameSeedSameSticksOtherSeedOtherSticks) {
  const Drive a = drive(kStraight, OperatorOptions{}, {0.0, 0.2, 0.1}, 42, 300);
  const Drive b = drive(kStraight, OperatorOptions{}, {0.0, 0.2, 0.1}, 42, 300);
  const Drive c = drive(kStraight, OperatorOptions{}, {0.0, 0.2, 0.1}, 43, 300);
  ASSERT_EQ(a.sticks.size(), b.sticks.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.sticks.size(); ++i) {
    EXPECT_EQ(a.sticks[i].linear, b.sticks[i].linear);
    EXPECT_EQ(a.sticks[i].angular, b.sticks[i].angular);
    if (i < c.sticks.size() && a.sticks[i].angular != c.sticks[i].angular) differs = true;
  }
  EXPECT_TRUE(differs) << "the hand noise must depend on the seed";
}

TEST(VirtualOperator, SticksStayInRangeWithTheDeadmanHeld) {
  OperatorOptions o;
  o.stick_noise = 0.5;  // a very shaky hand
  const Drive d = drive(kStraight, o, {0.0, -0.5, 1.0}, 9, 400);
  for (const auto& s : d.sticks) {
    EXPECT_TRUE(s.deadman);
    EXPECT_LE(std::abs(s.linear), 1.0);
    EXPECT_LE(std::abs(s.angular), 1.0);
  }
}

TEST(VirtualOperator, ReactionDelayActsOnAnOlderPose) {
  // With a delay of 3 ticks the operator's first 3 commands are those for
  // the start pose, whatever the pose fed in since.
  const rcss::TeleopMapping m = mapping();
  OperatorOptions o;
  o.reaction_delay_s = 3 * kPeriod;
  o.stick_noise = 0.0;
  o.speed_variation = 0.0;
  VirtualOperator op(kStraight, m, o);
  const sim::Pose start{0.0, 0.3, 0.0};
  op.reset(start, 1);
  const rcss::StickState first = op.update(start);
  const rcss::StickState later = op.update({1.0, -0.3, 0.5});  // a very different pose ...
  EXPECT_DOUBLE_EQ(first.angular, later.angular);             // ... not seen yet
  (void)op.update({1.0, -0.3, 0.5});
  (void)op.update({1.0, -0.3, 0.5});
  const rcss::StickState seen = op.update({1.0, -0.3, 0.5});
  EXPECT_NE(seen.angular, first.angular);
}

TEST(VirtualOperator, StickForInvertsTheMapping) {
  const rcss::TeleopMapping m = mapping();
  VirtualOperator op(kStraight, m, OperatorOptions{});
  // 0.3 m/s and -0.4 rad/s through the deadzone inverse and the mapping give
  // back the differential-drive wheel speeds of that twist.
  const rcss::WheelCommand w = stick_to_wheels(m, op.stick_for(0.3, -0.4));
  const rcss::WheelCommand exact = rcss::twist_to_wheels({0.3, -0.4}, m.config().geometry);
  EXPECT_NEAR(w.left_rad_s, exact.left_rad_s, 1e-6);
  EXPECT_NEAR(w.right_rad_s, exact.right_rad_s, 1e-6);
  EXPECT_TRUE(stick_to_wheels(m, op.stick_for(0.0, 0.0)).is_zero());
}

// Issue 28: the person-like operator. Its per-run draws lie in the
// documented ranges and differ from run to run, its stick moves in steps of
// the quantum and lags the hand, and it stops in the goal and holds there.
TEST(HumanOperator, DrawsPerRunInRangeQuantisedLaggingStickAndStopsInTheGoal) {
  const rcss::TeleopMapping m = mapping();
  OperatorOptions o = human_style(OperatorOptions{});
  o.period_s = kPeriod;
  EXPECT_DOUBLE_EQ(o.reaction_delay_s, 0.20);
  EXPECT_DOUBLE_EQ(o.reaction_delay_max_s, 0.30);
  EXPECT_DOUBLE_EQ(o.cruise_m_s, 0.24);
  EXPECT_DOUBLE_EQ(o.cruise_max_m_s, 0.40);
  EXPECT_DOUBLE_EQ(o.steer_gain_variation, 0.20);
  EXPECT_DOUBLE_EQ(o.stick_lag_s, 0.15);
  EXPECT_TRUE(o.stop_in_goal);
  VirtualOperator op(kStraight, m, o);
  op.set_goal(sim::Goal{{6.0, 0.0}, 0.4});
  double lo_speed = 1.0, hi_speed = 0.0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    op.reset({0.0, 0.0, 0.0}, seed);
    EXPECT_GE(op.run_delay_s(), 0.20);
    EXPECT_LE(op.run_delay_s(), 0.30);
    EXPECT_GE(op.run_cruise_m_s(), 0.24);
    EXPECT_LE(op.run_cruise_m_s(), 0.40);
    EXPECT_GE(op.run_steer_gain(), 0.8);
    EXPECT_LE(op.run_steer_gain(), 1.2);
    lo_speed = std::min(lo_speed, op.run_cruise_m_s());
    hi_speed = std::max(hi_speed, op.run_cruise_m_s());
  }
  EXPECT_LT(lo_speed, 0.28);  // the draws do spread over the range
  EXPECT_GT(hi_speed, 0.36);

  op.reset({0.0, 0.0, 0.0}, 3);
  sim::Pose p{0.0, 0.0, 0.0};
  double previous_linear = 0.0;
  int ticks_after_stop = 0;
  bool lagged = false;
  for (int i = 0; i < 2000 && ticks_after_stop < 60; ++i) {
    const rcss::StickState s = op.update(p);
    // Every axis value is a multiple of the quantum.
    EXPECT_NEAR(s.linear / 0.05, std::round(s.linear / 0.05), 1e-9) << i;
    EXPECT_NEAR(s.angular / 0.05, std::round(s.angular / 0.05), 1e-9) << i;
    if (i == 1) lagged = s.linear < 0.5;  // a lagging stick is not yet at cruise after two ticks
    previous_linear = s.linear;
    p = integrate(p, stick_to_wheels(m, s), m.config().geometry);
    if (op.stopping()) ++ticks_after_stop;
  }
  EXPECT_TRUE(lagged);
  ASSERT_TRUE(op.stopping());
  EXPECT_EQ(previous_linear, 0.0);  // held neutral
  // It stopped inside the goal circle, not at the route's end.
  EXPECT_LE(std::hypot(p.x_m - 6.0, p.y_m), 0.4);
  EXPECT_LT(p.x_m, 6.0);
}

TEST(HumanOperator, TheProjectOperatorMakesNoneOfItsDraws) {
  // Same seed, the project operator: the sticks of before issue 28 (its run
  // draws are the defaults, so its reports stay as they were).
  const rcss::TeleopMapping m = mapping();
  OperatorOptions o;
  o.period_s = kPeriod;
  VirtualOperator op(kStraight, m, o);
  op.reset({0.0, 0.0, 0.0}, 5);
  EXPECT_DOUBLE_EQ(op.run_delay_s(), 0.15);
  EXPECT_DOUBLE_EQ(op.run_cruise_m_s(), 0.30);
  EXPECT_DOUBLE_EQ(op.run_steer_gain(), 1.0);
}

TEST(StrayMonitor, TakesOverOffRouteWrongWayOrNearAnObstacleAndHandsBack) {
  StrayOptions o;
  StrayMonitor s(kStraight, o, kPeriod);
  const std::vector<double> far{3.0, 3.0, 3.0};
  const std::vector<double> near{3.0, 0.1, 3.0};
  const std::vector<double> angles{-30.0, 0.0, 30.0};
  s.reset(0.0);
  EXPECT_FALSE(s.update({1.0, 0.1, 0.0}, far, angles));   // 10 cm off, aligned: fine
  EXPECT_TRUE(s.update({1.1, 0.5, 0.0}, far, angles));    // 50 cm off: take over
  EXPECT_STREQ(s.last_reason(), "off_route");
  // Back on the route and aligned: hands back after hand_back_hold_s (20 ticks).
  int ticks = 0;
  while (s.update({1.2 + 0.01 * ticks, 0.02, 0.0}, far, angles) && ticks < 100) ++ticks;
  EXPECT_EQ(ticks, 19);
  EXPECT_EQ(s.takeovers(), 1);

  s.reset(0.0);
  EXPECT_TRUE(s.update({1.0, 0.0, kPi}, far, angles));  // on the route, facing back
  EXPECT_STREQ(s.last_reason(), "wrong_way");
  s.reset(0.0);
  EXPECT_TRUE(s.update({1.0, 0.0, 0.0}, near, angles));  // front sonar at 0.1 m
  EXPECT_STREQ(s.last_reason(), "about_to_collide");
}

}  // namespace
}  // namespace experiment
