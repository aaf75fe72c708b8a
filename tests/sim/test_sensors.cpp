// Sensor models: sequential sonar firing and hold, sonar noise and lost
// echoes, compass, caster, encoders.

#include <cmath>
#include <numeric>
#include <vector>

#include <gtest/gtest.h>

#include "sim_fixtures.hpp"

namespace {

using simtest::at_s;
using simtest::make;

TEST(Sonar, NoiseOffReadsTheExactGeometry) {
  // Wall x = 2 ahead of a robot at the origin: forward sonar 2 - 0.25 = 1.75.
  auto s = make(simtest::room({0, 0, 0}, {{{2, -3}, {2, 3}}}));
  EXPECT_NEAR(s.sensors().sonar_range_m[3], 1.75, 1e-12);
  const sim::BodySpec body;
  for (std::size_t i = 0; i < body.sonars.size(); ++i)
    EXPECT_EQ(s.sensors().sonar_range_m[i], sim::exact_sonar_range(s.world(), s.pose(), 0.25, body.sonars[i]));
}

TEST(Sonar, SensorsFireOneAfterAnotherAndHoldTheirValue) {
  auto s = make(simtest::room({-8, 0, 0}, {{{2, -3}, {2, 3}}}));
  const auto pings0 = s.sensors().sonar_pings;  // place() fired each once
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(pings0[i], 1u);
  // 10 ms per ping: after 30 ms sonars 0, 1, 2 have fired again, the rest not.
  s.advance_to(at_s(0.030));
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(s.sensors().sonar_pings[i], i < 3 ? 2u : 1u) << i;
  // A full cycle is 70 ms.
  s.advance_to(at_s(0.070));
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(s.sensors().sonar_pings[i], 2u) << i;

  // Moving towards the wall, the forward sonar (index 3) changes only when it pings.
  s.set_motor_power(true);
  s.set_wheel_setpoints(6.0, 6.0);
  s.advance_to(at_s(2.0));
  double held = s.sensors().sonar_range_m[3];
  std::uint64_t pings = s.sensors().sonar_pings[3];
  int changes = 0;
  for (int ms = 2001; ms <= 2700; ++ms) {
    s.advance_to(std::chrono::milliseconds(ms));
    const double now = s.sensors().sonar_range_m[3];
    if (s.sensors().sonar_pings[3] == pings) {
      EXPECT_EQ(now, held) << "value changed between pings at " << ms << " ms";
    } else {
      ++changes;
      pings = s.sensors().sonar_pings[3];
      held = now;
    }
  }
  EXPECT_EQ(changes, 10);  // 700 ms / 70 ms
}

TEST(Sonar, GaussianNoiseAndLostEchoes) {
  // Robot standing still 1.75 m from a wall; ping the forward sonar many times.
  sim::SimOptions o;  // sigma = 0.01 + 0.01 * 1.75 = 0.0275 m, 2 % lost echoes
  auto s = make(simtest::room({0, 0, 0}, {{{2, -3}, {2, 3}}}), o, 5);
  std::vector<double> good;
  int lost = 0;
  std::uint64_t pings = s.sensors().sonar_pings[3];
  for (int k = 1; k <= 7 * 4000; ++k) {
    s.advance_to(at_s(0.01 * k));
    if (s.sensors().sonar_pings[3] == pings) continue;
    pings = s.sensors().sonar_pings[3];
    const double r = s.sensors().sonar_range_m[3];
    if (r == 3.0) ++lost; else good.push_back(r);
  }
  const double n = static_cast<double>(good.size() + lost);
  EXPECT_EQ(n, 4000.0);
  const double mean = std::accumulate(good.begin(), good.end(), 0.0) / good.size();
  double var = 0.0;
  for (double g : good) var += (g - mean) * (g - mean);
  const double sd = std::sqrt(var / (good.size() - 1));
  EXPECT_NEAR(mean, 1.75, 0.003);
  EXPECT_NEAR(sd, 0.0275, 0.003);
  EXPECT_NEAR(lost / n, 0.02, 0.008);

  // Noise scale 0 gives the exact value again.
  s.set_noise_scale(0.0);
  s.advance_to(at_s(0.01 * (7 * 4000 + 7)));
  EXPECT_EQ(s.sensors().sonar_range_m[3], 1.75);
}

TEST(Compass, NoiseFreeEqualsHeadingWrapped) {
  auto s = make(simtest::room({0, 0, sim::deg_to_rad(170)}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(-2.0, 2.0);  // turns CCW through +180 deg
  s.advance_to(at_s(1.0));
  const double heading_deg = sim::rad_to_deg(s.pose().heading_rad);
  EXPECT_NEAR(s.sensors().compass_heading_deg, heading_deg, 0.5);  // sampled up to 10 ms earlier
  EXPECT_GT(s.sensors().compass_heading_deg, -180.0);
  EXPECT_LE(s.sensors().compass_heading_deg, 180.0);
  EXPECT_LT(heading_deg, 0.0);  // it did wrap past 180
}

TEST(Compass, GaussianNoise) {
  sim::SimOptions o;
  o.noise.sonar_dropout_probability = 0.0;
  auto s = make(simtest::room({0, 0, sim::deg_to_rad(30)}), o, 3);
  double sum = 0.0, sum2 = 0.0;
  const int n = 4000;
  for (int k = 1; k <= n; ++k) {
    s.advance_to(at_s(0.01 * k));
    const double e = s.sensors().compass_heading_deg - 30.0;
    sum += e;
    sum2 += e * e;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.1);
  EXPECT_NEAR(std::sqrt(sum2 / n), 1.0, 0.08);
}

TEST(Caster, TrailsStraightAndSwingsOutInATurn) {
  auto s = make(simtest::room({-5, 0, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(4.0, 4.0);
  s.advance_to(at_s(3.0));
  EXPECT_NEAR(s.sensors().caster_angle_deg, 0.0, 0.01);
  // Turning left, the pivot behind the axle swings right, so the caster
  // turns clockwise (negative). In steady state its no-slip condition
  //   -v sin(phi) - w d cos(phi) = w * trail
  // holds (d = 0.18 m, trail = 0.04 m).
  s.set_wheel_setpoints(3.0, 5.0);
  s.advance_to(at_s(8.0));
  const double phi = sim::deg_to_rad(s.sensors().caster_angle_deg);
  const double v = s.linear_speed_m_s();
  const double w = s.angular_speed_rad_s();
  EXPECT_LT(phi, 0.0);
  EXPECT_NEAR(-v * std::sin(phi) - w * 0.18 * std::cos(phi), w * 0.04, 1e-3);
  // Reversing flips it round to trail the other way (about 180 deg).
  s.set_wheel_setpoints(-4.0, -4.0);
  s.advance_to(at_s(14.0));
  EXPECT_GT(std::abs(s.sensors().caster_angle_deg), 179.0);
}

TEST(Encoders, CountWholeTicksOfWheelRotation) {
  auto s = make(simtest::room({-8, 0, 0}));
  s.set_motor_power(true);
  s.set_wheel_setpoints(5.0, 5.0);
  s.advance_to(at_s(4.0));
  s.set_wheel_setpoints(0.0, 0.0);
  s.advance_to(at_s(7.0));
  // Straight line: wheel angle = distance / radius; 2048 ticks per turn.
  const double distance_m = s.pose().x_m - (-8.0);
  const double expected_ticks = distance_m / 0.08 / (2.0 * M_PI) * 2048.0;
  EXPECT_NEAR(static_cast<double>(s.sensors().encoder_ticks[0]), expected_ticks, 1.0);
  EXPECT_EQ(s.sensors().encoder_ticks[0], s.sensors().encoder_ticks[1]);
  // Stopped: the PID holds the wheel within a tick or so, and the measured
  // speed is quantised to whole ticks per 20 ms window (0.1534 rad/s).
  const double quantum = 2.0 * M_PI / 2048.0 / 0.02;
  const double measured = s.sensors().wheel_speed_rad_s[0];
  EXPECT_LE(std::abs(measured), quantum + 1e-9);
  EXPECT_NEAR(measured / quantum, std::round(measured / quantum), 1e-6);
}

}  // namespace
