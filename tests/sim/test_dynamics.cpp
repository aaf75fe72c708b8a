// Drive dynamics, the MCM's PID loops, collisions, determinism. All on the
// simulation's own clock: time moves only in advance_to().

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "sim_fixtures.hpp"

namespace {

using simtest::at_s;
using simtest::make;

TEST(Dynamics, StraightLineSpeedIsWheelSpeedTimesRadius) {
  auto s = make(simtest::room({-8, 0, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(5.0, 5.0);  // 5 rad/s * 0.08 m = 0.40 m/s
  s.advance_to(at_s(3.0));          // settle
  const sim::Pose a = s.pose();
  s.advance_to(at_s(8.0));
  const sim::Pose b = s.pose();
  const double speed = std::hypot(b.x_m - a.x_m, b.y_m - a.y_m) / 5.0;
  EXPECT_NEAR(speed, 0.40, 0.40 * 0.002);
  EXPECT_NEAR(b.y_m, 0.0, 1e-6);  // straight
  EXPECT_NEAR(b.heading_rad, 0.0, 1e-9);
  EXPECT_NEAR(s.linear_speed_m_s(), 0.40, 0.01);
}

TEST(Dynamics, SpinRateFollowsFromTheWheelBase) {
  auto s = make(simtest::room());
  s.set_motor_power(true);
  s.set_wheel_setpoints(-3.0, 3.0);  // omega = (3 - -3) * 0.08 / 0.40 = 1.2 rad/s
  s.advance_to(at_s(2.0));
  double turned = 0.0;
  double last = s.pose().heading_rad;
  for (int k = 1; k <= 300; ++k) {  // 3 s in 10 ms steps, unwrapping the heading
    s.advance_to(at_s(2.0 + 0.01 * k));
    turned += sim::wrap_rad(s.pose().heading_rad - last);
    last = s.pose().heading_rad;
  }
  EXPECT_NEAR(turned / 3.0, 1.2, 1.2 * 0.003);
  // Spinning in place: the centre stays put (to within the sub-millimetre
  // wobble of two independently quantised PID loops starting up).
  EXPECT_NEAR(s.pose().x_m, 0.0, 1e-3);
  EXPECT_NEAR(s.pose().y_m, 0.0, 1e-3);
}

TEST(Dynamics, ArcRadiusFromTheWheelSpeeds) {
  // Left 4, right 6 rad/s: v = (4+6)/2 * 0.08 = 0.4 m/s, w = (6-4) * 0.08 / 0.4 = 0.4 rad/s,
  // so the centre moves on a circle of radius v / w = 1.0 m.
  auto s = make(simtest::room({0, -2, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(4.0, 6.0);
  s.advance_to(at_s(3.0));
  EXPECT_NEAR(s.linear_speed_m_s(), 0.4, 0.005);
  EXPECT_NEAR(s.angular_speed_rad_s(), 0.4, 0.005);
}

// [hal.sim.wheel_error] (issue 13): the real wheels differ from the nominal
// geometry. The PID holds each wheel's angular speed (its encoder), so a
// larger left wheel covers more ground at the same setpoint and the robot
// curves clockwise although both encoders count alike.
TEST(WheelError, ALargerLeftWheelCurvesTheRobotAtEqualEncoderRates) {
  sim::SimOptions o = simtest::exact();
  o.wheel_error.left_radius_fraction = 0.02;
  auto s = make(simtest::room({-8, 0, 0}), o);
  s.set_motor_power(true);
  s.set_wheel_setpoints(5.0, 5.0);
  s.advance_to(at_s(3.0));
  const auto ticks_before = s.sensors().encoder_ticks;
  s.advance_to(at_s(5.0));
  const auto ticks_after = s.sensors().encoder_ticks;
  // Left 5 x 0.0816 = 0.408 m/s, right 5 x 0.08 = 0.400 m/s, base 0.40 m:
  // w = (0.400 - 0.408) / 0.40 = -0.02 rad/s.
  EXPECT_NEAR(s.angular_speed_rad_s(), -0.02, 0.002);
  EXPECT_NEAR(s.linear_speed_m_s(), 0.404, 0.005);
  EXPECT_NEAR(static_cast<double>(ticks_after[0] - ticks_before[0]),
              static_cast<double>(ticks_after[1] - ticks_before[1]), 3.0);
}

TEST(WheelError, AWiderTrueBaseTurnsSlowerThanTheNominalOneSays) {
  sim::SimOptions o = simtest::exact();
  o.wheel_error.base_fraction = 0.1;
  auto s = make(simtest::room(), o);
  s.set_motor_power(true);
  s.set_wheel_setpoints(-3.0, 3.0);  // nominal 1.2 rad/s; true base 0.44 m: 6 x 0.08 / 0.44
  s.advance_to(at_s(3.0));
  EXPECT_NEAR(s.angular_speed_rad_s(), 6.0 * 0.08 / 0.44, 0.01);
}

TEST(WheelError, OutOfRangeErrorsNameTheField) {
  sim::SimOptions o;
  o.wheel_error.right_radius_fraction = -0.5;
  auto r = sim::Simulation::create(simtest::room(), sim::BodySpec{}, o, 1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("sim.wheel_error.right_radius_fraction:", 0), 0u) << r.error().message;
  sim::SimOptions wide;
  wide.wheel_error.base_fraction = 0.2;  // 0.48 m fits the 0.5 m body
  EXPECT_TRUE(sim::Simulation::create(simtest::room(), sim::BodySpec{}, wide, 1).ok());
  sim::BodySpec b;
  b.wheel_base_m = 0.46;
  auto too_wide = sim::Simulation::create(simtest::room(), b, wide, 1);  // 0.552 m does not
  ASSERT_FALSE(too_wide.ok());
  EXPECT_EQ(too_wide.error().message.rfind("sim.wheel_error.base_fraction:", 0), 0u) << too_wide.error().message;
}

TEST(MotorControl, PidStepResponseSettlesAndMeasuredLagsCommanded) {
  auto s = make(simtest::room({-8, 0, 0}));
  s.set_motor_power(true);
  const double target = 5.0;
  s.set_wheel_setpoints(target, target);
  double peak = 0.0;
  double t_rise = -1.0;
  double mismatch_at_50ms = 0.0;
  for (int ms = 1; ms <= 2000; ++ms) {
    s.advance_to(std::chrono::milliseconds(ms));
    const double w = s.true_wheel_speed_rad_s()[sim::kLeft];
    peak = std::max(peak, w);
    if (t_rise < 0 && w >= 0.9 * target) t_rise = ms / 1000.0;
    if (ms == 50) mismatch_at_50ms = target - s.sensors().wheel_speed_rad_s[sim::kLeft];
  }
  // Torque-limited: 3 N m per wheel cannot reach 5 rad/s in 50 ms.
  EXPECT_GT(mismatch_at_50ms, 2.0);
  // Rises in a realistic 0.1..0.5 s, overshoots less than 5 %.
  EXPECT_GT(t_rise, 0.1);
  EXPECT_LT(t_rise, 0.5);
  EXPECT_LT(peak, target * 1.05);
  // Settled: within 1 % over the last second.
  for (int ms = 2001; ms <= 3000; ms += 10) {
    s.advance_to(std::chrono::milliseconds(ms));
    EXPECT_NEAR(s.true_wheel_speed_rad_s()[sim::kLeft], target, 0.05);
    // The MCM's measurement is quantised by the encoder (2048 ticks over
    // 20 ms: 0.153 rad/s steps) but stays within one step.
    EXPECT_NEAR(s.sensors().wheel_speed_rad_s[sim::kLeft], target, 0.16);
  }
}

TEST(MotorControl, SetpointsClampedToTheMotorLimit) {
  auto s = make(simtest::room({-8, 0, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(100.0, -100.0);
  EXPECT_EQ(s.setpoints_rad_s()[0], 8.0);
  EXPECT_EQ(s.setpoints_rad_s()[1], -8.0);
  s.set_wheel_setpoints(std::nan(""), 1.0);
  EXPECT_EQ(s.setpoints_rad_s()[0], 0.0);
}

TEST(MotorControl, NoMotionWithoutPower) {
  auto s = make(simtest::room());
  s.set_wheel_setpoints(5.0, 5.0);  // power is off after create()
  s.advance_to(at_s(2.0));
  EXPECT_EQ(s.pose().x_m, 0.0);
  s.set_motor_power(true);
  s.set_wheel_setpoints(5.0, 5.0);
  s.advance_to(at_s(4.0));
  EXPECT_GT(s.pose().x_m, 0.3);
  s.set_motor_power(false);  // the motors brake to a stop
  s.advance_to(at_s(7.0));
  EXPECT_NEAR(s.linear_speed_m_s(), 0.0, 1e-3);
}

TEST(Collision, DrivingIntoAWallStopsAtTheWallWithBumperAndLatchedEstop) {
  // Wall x = 1; the body (radius 0.25) touches it with its centre at x = 0.75.
  auto s = make(simtest::room({0, 0, 0}, {{{1, -2}, {1, 2}}}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(6.0, 6.0);
  for (int k = 1; k <= 100; ++k) {
    s.advance_to(at_s(0.05 * k));
    ASSERT_LE(s.pose().x_m, 0.75) << "body passed into the wall at t = " << 0.05 * k;
  }
  EXPECT_NEAR(s.pose().x_m, 0.75, 1e-4);
  EXPECT_GT(s.collision_count(), 0u);
  EXPECT_TRUE(s.sensors().estop);
  EXPECT_EQ(s.estop_cause(), sim::EstopCause::collision);
  EXPECT_FALSE(s.sensors().motor_power);
  EXPECT_EQ(s.sensors().bumper_bits, 0x01);  // the front segment
  EXPECT_EQ(s.linear_speed_m_s(), 0.0);

  // Latched: new setpoints do nothing until reset.
  s.set_wheel_setpoints(-4.0, -4.0);
  s.advance_to(at_s(6.0));
  EXPECT_NEAR(s.pose().x_m, 0.75, 1e-4);
  EXPECT_TRUE(s.sensors().estop);

  // Reset: setpoints are zero, nothing moves until a new command; backing off works.
  s.reset_emergency_stop();
  EXPECT_FALSE(s.sensors().estop);
  EXPECT_EQ(s.setpoints_rad_s()[0], 0.0);
  s.advance_to(at_s(7.0));
  EXPECT_NEAR(s.pose().x_m, 0.75, 1e-3);
  s.set_wheel_setpoints(-4.0, -4.0);
  s.advance_to(at_s(9.0));
  EXPECT_LT(s.pose().x_m, 0.5);
  EXPECT_EQ(s.sensors().bumper_bits, 0);
  EXPECT_FALSE(s.sensors().estop);
}

TEST(Collision, CircleFromTheSideSetsTheSideBumper) {
  // Robot heading +y (90 deg) drives into a disc of radius 0.5 at (0, 1.5):
  // it stops with its centre at 1.5 - 0.5 - 0.25 = 0.75, the contact straight
  // ahead (bit 0). With 8 segments of 45 deg, bit 2 is centred at +90 deg
  // (left) and bit 6 at -90 deg (right).
  auto s = make(simtest::room({0, 0, sim::deg_to_rad(90)}, {}, {{{0, 1.5}, 0.5}}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(5.0, 5.0);
  s.advance_to(at_s(5.0));
  EXPECT_NEAR(s.pose().y_m, 0.75, 1e-4);  // 1.5 - 0.5 - 0.25
  EXPECT_EQ(s.sensors().bumper_bits, 0x01);
  EXPECT_TRUE(s.sensors().estop);
  // The same contact seen with the robot turned by -90 deg is on its left.
  EXPECT_EQ(sim::bumper_bits(s.world(), {0, 0.75, 0}, 0.25, 0.002, 8), 0x04);
  EXPECT_EQ(sim::bumper_bits(s.world(), {0, 0.75, sim::deg_to_rad(180)}, 0.25, 0.002, 8), 0x40);
}

TEST(Collision, CommandedEstopCutsPowerAndBrakes) {
  auto s = make(simtest::room({-8, 0, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(6.0, 6.0);
  s.advance_to(at_s(3.0));
  s.emergency_stop();
  EXPECT_EQ(s.estop_cause(), sim::EstopCause::command);
  s.advance_to(at_s(5.0));
  EXPECT_NEAR(s.linear_speed_m_s(), 0.0, 1e-3);
}

TEST(Collision, PlaceRejectsOverlapAndResets) {
  auto s = make(simtest::room({0, 0, 0}, {{{1, -2}, {1, 2}}}));
  auto bad = s.place({0.8, 0, 0});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "collision");
  s.emergency_stop();
  ASSERT_TRUE(s.place({-1, 0, 0}).ok());
  EXPECT_FALSE(s.sensors().estop);
  EXPECT_EQ(s.pose().x_m, -1.0);
}

// A drive with noise on, recorded every 50 ms.
std::vector<double> trace(std::uint64_t seed) {
  sim::SimOptions o;  // default noise
  auto s = make(simtest::room({0, 0, 0}, {{{2, -3}, {2, 3}}}, {{{-1, 1.2}, 0.4}}), o, seed);
  s.set_motor_power(true);
  std::vector<double> out;
  for (int k = 1; k <= 100; ++k) {
    s.set_wheel_setpoints(2.0 + std::sin(0.1 * k), 2.0 - std::sin(0.1 * k));
    s.advance_to(at_s(0.05 * k));
    const auto& z = s.sensors();
    for (std::size_t i = 0; i < z.sonar_count; ++i) out.push_back(z.sonar_range_m[i]);
    out.push_back(z.compass_heading_deg);
    out.push_back(z.caster_angle_deg);
    out.push_back(static_cast<double>(z.encoder_ticks[0]));
    out.push_back(s.pose().x_m);
  }
  return out;
}

TEST(Determinism, SameSeedSameTraceDifferentSeedDifferentTrace) {
  const auto a = trace(42);
  const auto b = trace(42);
  const auto c = trace(43);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a, b);  // bit for bit
  EXPECT_NE(a, c);
}

TEST(Determinism, ReseedRestartsTheNoise) {
  sim::SimOptions o;
  auto s1 = make(simtest::room({0, 0, 0}, {{{2, -3}, {2, 3}}}), o, 7);
  auto s2 = make(simtest::room({0, 0, 0}, {{{2, -3}, {2, 3}}}), o, 99);
  s2.reseed(7);
  // Both generators restart from 7 before the same placement.
  s1.reseed(7);
  ASSERT_TRUE(s1.place({0, 0, 0}).ok());
  ASSERT_TRUE(s2.place({0, 0, 0}).ok());
  s1.advance_to(at_s(1.0));
  s2.advance_to(at_s(1.0));
  EXPECT_EQ(s1.sensors().sonar_range_m, s2.sensors().sonar_range_m);
  EXPECT_EQ(s1.sensors().compass_heading_deg, s2.sensors().compass_heading_deg);
}

TEST(Options, InvalidOptionsNameTheField) {
  sim::BodySpec b;
  b.wheel_base_m = 0.6;  // wider than the 0.5 m body
  auto r = sim::Simulation::create(simtest::room(), b, sim::SimOptions{}, 1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_sim_options");
  EXPECT_EQ(r.error().message.rfind("robot.wheel_base_m:", 0), 0u) << r.error().message;

  sim::SimOptions o;
  o.pid.rate_hz = 300;  // 1000 Hz physics is not a multiple
  auto p = sim::Simulation::create(simtest::room(), sim::BodySpec{}, o, 1);
  ASSERT_FALSE(p.ok());
  EXPECT_EQ(p.error().message.rfind("sim.pid.rate_hz:", 0), 0u) << p.error().message;

  sim::BodySpec h;
  h.sonars[2].half_angle_deg = 95;
  auto q = sim::Simulation::create(simtest::room(), h, sim::SimOptions{}, 1);
  ASSERT_FALSE(q.ok());
  EXPECT_EQ(q.error().message.rfind("robot.sonars[2].half_angle_deg:", 0), 0u) << q.error().message;
}

}  // namespace
