// The "realistic sensors" effects (issue 34): sonar echoes by the angle of
// incidence, corners and edges, cross-talk, wheels that slip beyond the
// traction limit, a compass bent by magnetic disturbance zones. Every test
// is deterministic: noise sigmas and lost echoes are set to 0 where a
// reading is compared with geometry.

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

constexpr double kBody = 0.25;

sim::World walled_world(std::vector<sim::Segment> walls, sim::Pose start = {0, 0, 0}) {
  sim::World w;
  w.name = "realism";
  w.walls = std::move(walls);
  w.starts = {start};
  w.route = {{start.x_m, start.y_m}, {start.x_m + 1, start.y_m}};
  w.goal = {{start.x_m + 1, start.y_m}, 0.5};
  return w;
}

sim::SonarSpec ahead() { return sim::SonarSpec{0.0, 15.0, 0.10, 3.0}; }

// Echo model on, noise on (scale 1) but every noise sigma 0: geometry only.
sim::SimOptions echo_only() {
  sim::SimOptions o;
  o.noise = {};
  o.noise.sonar_sigma_m = 0.0;
  o.noise.sonar_sigma_fraction = 0.0;
  o.noise.sonar_dropout_probability = 0.0;
  o.noise.compass_sigma_deg = 0.0;
  o.noise.caster_sigma_deg = 0.0;
  o.echo.enabled = true;
  return o;
}

sim::BodySpec one_sonar() {
  sim::BodySpec b;
  b.sonars = {ahead()};
  return b;
}

// A wall along x = 1 from y = -5 to 5; the sensor at the origin turned by
// `deg` from the wall's normal.
const sim::World kWallAhead = walled_world({{{1.0, -5.0}, {1.0, 5.0}}});

TEST(Echo, PerpendicularWallReadsItsDistance) {
  const double r = sim::echo_sonar_range(kWallAhead, {0, 0, 0}, kBody, ahead(), sim::EchoOptions{});
  EXPECT_NEAR(r, 1.0 - kBody, 1e-12);
}

TEST(Echo, WallBeyondTheCriticalAngleReadsMax) {
  const sim::EchoOptions echo;  // SRF08 default, 27.5 deg
  const sim::Pose turned{0, 0, sim::deg_to_rad(35.0)};
  // The wall is inside the cone (the nearest-point model sees it)...
  EXPECT_LT(sim::exact_sonar_range(kWallAhead, turned, kBody, ahead()), 3.0);
  // ...but struck 35 deg from its normal the sound reflects away.
  EXPECT_EQ(sim::echo_sonar_range(kWallAhead, turned, kBody, ahead(), echo), 3.0);
  // Within the critical angle it reads the perpendicular distance from the sensor.
  const sim::Pose slight{0, 0, sim::deg_to_rad(20.0)};
  const double apex_x = kBody * std::cos(sim::deg_to_rad(20.0));
  EXPECT_NEAR(sim::echo_sonar_range(kWallAhead, slight, kBody, ahead(), echo), 1.0 - apex_x, 1e-12);
}

TEST(Echo, TheSensorsOwnCriticalAngleOverridesTheModelDefault) {
  sim::SonarSpec narrow = ahead();
  narrow.critical_angle_deg = 10.0;
  const sim::Pose slight{0, 0, sim::deg_to_rad(20.0)};
  EXPECT_EQ(sim::echo_sonar_range(kWallAhead, slight, kBody, narrow, sim::EchoOptions{}), 3.0);
}

TEST(Echo, ConcaveCornerInsideTheConeReadsItsDistance) {
  // Walls x = 2 and y = 2 meeting at (2, 2); the sensor looks at the corner,
  // 45 deg from both walls' normals: neither wall echoes, the corner does.
  const sim::World corner = walled_world({{{2.0, -5.0}, {2.0, 2.0}}, {{-5.0, 2.0}, {2.0, 2.0}}});
  const sim::Pose at_corner{0, 0, sim::deg_to_rad(45.0)};
  const double expected = 2.0 * std::sqrt(2.0) - kBody;
  EXPECT_NEAR(sim::echo_sonar_range(corner, at_corner, kBody, ahead(), sim::EchoOptions{}), expected, 1e-9);
  // The same vertex as a free wall end (one wall only) is an edge: at 2.6 m
  // it is beyond the edge range (1 m) and the oblique wall sends nothing back.
  const sim::World one_wall = walled_world({{{2.0, -5.0}, {2.0, 2.0}}});
  EXPECT_EQ(sim::echo_sonar_range(one_wall, at_corner, kBody, ahead(), sim::EchoOptions{}), 3.0);
  sim::EchoOptions far_edges;
  far_edges.edge_range_m = 3.0;
  EXPECT_NEAR(sim::echo_sonar_range(one_wall, at_corner, kBody, ahead(), far_edges), expected, 1e-9);
}

TEST(Echo, ACornerBehindAWallIsNotHeard) {
  // A wall x = 1 (y 0.3 .. 2) stands between the sensor and the corner:
  // struck 45 deg from its normal it sends nothing back itself, its ends lie
  // outside the cone, and it blocks the path to the corner.
  const sim::World hidden = walled_world({{{2.0, -5.0}, {2.0, 2.0}}, {{-5.0, 2.0}, {2.0, 2.0}}, {{1.0, 0.3}, {1.0, 2.0}}});
  const sim::Pose at_corner{0, 0, sim::deg_to_rad(45.0)};
  EXPECT_EQ(sim::echo_sonar_range(hidden, at_corner, kBody, ahead(), sim::EchoOptions{}), 3.0);
}

TEST(Echo, SimulationUsesTheModelWhenEnabledAndNotAtNoiseZero) {
  const sim::World w = walled_world({{{1.0, -5.0}, {1.0, 5.0}}}, {0, 0, sim::deg_to_rad(35.0)});
  auto on = sim::Simulation::create(w, one_sonar(), echo_only(), 1);
  ASSERT_TRUE(on.ok()) << on.error().message;
  EXPECT_EQ(on->sensors().sonar_range_m[0], 3.0);
  sim::SimOptions zero = echo_only();
  zero.noise_scale = 0.0;  // "exact geometry": the nearest point in the cone, as before
  auto off = sim::Simulation::create(w, one_sonar(), zero, 1);
  ASSERT_TRUE(off.ok());
  EXPECT_NEAR(off->sensors().sonar_range_m[0], sim::exact_sonar_range(w, w.starts[0], kBody, ahead()), 1e-12);
  EXPECT_LT(off->sensors().sonar_range_m[0], 3.0);
}

TEST(Echo, CrosstalkReadsTheNeighboursEchoShort) {
  // Sonar 0 faces a wall 2.75 m away (from its apex); sonar 1 faces open
  // space. With cross-talk certain, sonar 1, fired 10 ms later, hears sonar
  // 0's echo, which has already travelled 343 m/s x 10 ms = 3.43 m of its
  // 5.5 m round trip: it reads 2.75 - 1.715 m.
  const sim::World w = walled_world({{{3.0, -1.0}, {3.0, 1.0}}});
  sim::BodySpec b;
  b.sonars = {ahead(), sim::SonarSpec{180.0, 15.0, 0.10, 3.0}};
  sim::SimOptions o = echo_only();
  o.echo.crosstalk_probability = 1.0;
  auto s = sim::Simulation::create(w, b, o, 7);
  ASSERT_TRUE(s.ok());
  EXPECT_NEAR(s->sensors().sonar_range_m[0], 2.75, 1e-12);
  EXPECT_NEAR(s->sensors().sonar_range_m[1], 2.75 - 343.0 * 0.01 / 2.0, 1e-9);
  o.echo.crosstalk_probability = 0.0;
  auto quiet = sim::Simulation::create(w, b, o, 7);
  ASSERT_TRUE(quiet.ok());
  EXPECT_EQ(quiet->sensors().sonar_range_m[1], 3.0);
}

TEST(Echo, RealisticTracesAreDeterministic) {
  sim::World w = walled_world({{{-3, -3}, {3, -3}}, {{3, -3}, {3, 3}}, {{3, 3}, {-3, 3}}, {{-3, 3}, {-3, -3}}});
  sim::SimOptions o;
  sim::make_realistic(o);
  auto run = [&](std::uint64_t seed) {
    auto s = sim::Simulation::create(w, sim::BodySpec{}, o, seed);
    EXPECT_TRUE(s.ok());
    s->set_motor_power(true);
    s->set_wheel_setpoints(3.0, 5.0);
    std::vector<double> trace;
    for (int k = 1; k <= 300; ++k) {
      s->advance_to(common::from_seconds(0.01 * k));
      for (std::size_t i = 0; i < s->sensors().sonar_count; ++i) trace.push_back(s->sensors().sonar_range_m[i]);
      trace.push_back(s->sensors().compass_heading_deg);
    }
    return trace;
  };
  EXPECT_EQ(run(3), run(3));
  EXPECT_NE(run(3), run(4));
}

// ---- Traction ----

sim::World open_floor() {
  return walled_world({{{-50, -50}, {50, -50}}, {{50, -50}, {50, 50}}, {{50, 50}, {-50, 50}}, {{-50, 50}, {-50, -50}}});
}

struct SlipRun {
  std::uint64_t slip_substeps = 0;
  double true_m = 0.0;      // distance the body moved
  double encoder_m = 0.0;   // distance the encoders say (mean of the wheels)
};

// Drives straight with the setpoint ramped from 0 to `speed_rad_s` over
// `ramp_s` seconds, then holds it, for 3 s in all.
SlipRun drive(double mu, double speed_rad_s, double ramp_s) {
  sim::SimOptions o;
  o.noise_scale = 0.0;
  o.traction.friction_coefficient = mu;
  auto s = sim::Simulation::create(open_floor(), sim::BodySpec{}, o, 1);
  EXPECT_TRUE(s.ok()) << s.error().message;
  s->set_motor_power(true);
  for (int k = 1; k <= 3000; ++k) {
    const double t = 0.001 * k;
    const double sp = ramp_s > 0.0 ? speed_rad_s * std::min(1.0, t / ramp_s) : speed_rad_s;
    s->set_wheel_setpoints(sp, sp);
    s->advance_to(common::from_seconds(t));
  }
  SlipRun r;
  r.slip_substeps = s->slip_substeps();
  r.true_m = std::hypot(s->pose().x_m, s->pose().y_m);
  const double rad_per_tick = 2.0 * sim::kPi / 2048.0;
  r.encoder_m = 0.5 * static_cast<double>(s->sensors().encoder_ticks[0] + s->sensors().encoder_ticks[1]) * rad_per_tick * 0.08;
  return r;
}

TEST(Traction, AStepBeyondTheLimitSlipsAndTheEncodersOvercount) {
  // mu 0.1: at most 0.1 x 0.75 x 392 N / 2 = 14.7 N per wheel, while the
  // motors' current limit pushes 3 N m / 0.08 m = 37.5 N.
  const SlipRun r = drive(0.1, 8.0, 0.0);
  EXPECT_GT(r.slip_substeps, 50u);
  EXPECT_GT(r.encoder_m, r.true_m + 0.02);
}

TEST(Traction, BelowTheLimitNothingSlips) {
  // The same floor, the setpoint ramped over 2 s: about 0.2 m/s^2, some
  // 4 N per wheel with rolling resistance, far below 14.7 N.
  const SlipRun gentle = drive(0.1, 4.0, 2.0);
  EXPECT_EQ(gentle.slip_substeps, 0u);
  EXPECT_NEAR(gentle.encoder_m, gentle.true_m, 0.002);
  // A good floor (mu 0.6, 88 N per wheel) takes the hard step without slipping.
  const SlipRun grip = drive(0.6, 8.0, 0.0);
  EXPECT_EQ(grip.slip_substeps, 0u);
  EXPECT_NEAR(grip.encoder_m, grip.true_m, 0.002);
}

TEST(Traction, AFastTurnOnASlipperyPatchDriftsTheHeading) {
  // Spinning on the spot with the wheels at +-6 rad/s on a patch of mu 0.1:
  // the encoders' heading runs ahead of the true heading.
  sim::World w = open_floor();
  w.floors.push_back(sim::FloorPatch{{-2, -2}, {2, 2}, 0.1});
  sim::SimOptions o;
  o.noise_scale = 0.0;
  auto s = sim::Simulation::create(w, sim::BodySpec{}, o, 1);
  ASSERT_TRUE(s.ok()) << s.error().message;
  s->set_motor_power(true);
  s->set_wheel_setpoints(-6.0, 6.0);
  double true_turn = 0.0;
  double last = s->pose().heading_rad;
  for (int k = 1; k <= 1000; ++k) {
    s->advance_to(common::from_seconds(0.001 * k));
    true_turn += std::remainder(s->pose().heading_rad - last, 2.0 * sim::kPi);
    last = s->pose().heading_rad;
  }
  const double rad_per_tick = 2.0 * sim::kPi / 2048.0;
  const auto& t = s->sensors().encoder_ticks;
  const double encoder_turn = static_cast<double>(t[1] - t[0]) * rad_per_tick * 0.08 / 0.40;
  EXPECT_GT(s->slip_substeps(), 0u);
  EXPECT_GT(encoder_turn, true_turn + 0.05);
  // Off the patch (no world friction, no traction setting) the same turn does not slip.
  w.floors.clear();
  auto grip = sim::Simulation::create(w, sim::BodySpec{}, o, 1);
  ASSERT_TRUE(grip.ok());
  grip->set_motor_power(true);
  grip->set_wheel_setpoints(-6.0, 6.0);
  grip->advance_to(common::from_seconds(1.0));
  EXPECT_EQ(grip->slip_substeps(), 0u);
}

// ---- Compass near steel ----

TEST(Compass, ADisturbanceZoneOffsetsByItsAmountAtTheCentreAndFades) {
  sim::World w = open_floor();
  w.magnetic_zones.push_back(sim::MagneticZone{{5.0, 0.0}, 20.0, 1.0});
  sim::SimOptions o;
  o.noise_scale = 0.0;
  auto s = sim::Simulation::create(w, sim::BodySpec{}, o, 1);
  ASSERT_TRUE(s.ok());
  const double heading = 30.0;
  auto compass_at = [&](double x) {
    EXPECT_TRUE(s->place({x, 0.0, sim::deg_to_rad(heading)}).ok());
    return s->sensors().compass_heading_deg - heading;
  };
  EXPECT_NEAR(compass_at(5.0), 20.0, 1e-9);   // the centre: the full offset
  EXPECT_NEAR(compass_at(6.0), 10.0, 1e-9);   // one radius away: half
  EXPECT_NEAR(compass_at(8.0), 20.0 / 28.0, 1e-9);  // three radii: 1 / (1 + 27)
  EXPECT_LT(std::abs(compass_at(-20.0)), 0.002);  // 25 m away: nothing to speak of
}

// ---- World files ----

std::string world_text(const std::string& extra) {
  return R"({"name": "w", "walls": [[0,0,10,0]], "starts": [[5,2,0]], "route": [[5,2],[6,2]], "goal": [6,2,0.5])" +
         extra + "}";
}

TEST(WorldFile, ReadsFrictionFloorsAndMagneticZones) {
  auto w = sim::parse_world(world_text(R"(, "friction": 0.6, "floors": [[1,1,3,3,0.1]], "magnetic_zones": [[4,4,15,0.8]])"),
                            "x.json");
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->friction_at({2, 2}, 0.0), 0.1);
  EXPECT_EQ(w->friction_at({5, 5}, 0.0), 0.6);
  EXPECT_NEAR(w->magnetic_offset_deg({4, 4}), 15.0, 1e-12);
}

std::string world_error(const std::string& extra) {
  auto w = sim::parse_world(world_text(extra), "x.json");
  EXPECT_FALSE(w.ok()) << extra;
  return w.ok() ? "" : w.error().message;
}

TEST(WorldFile, TyposAndBadValuesNameTheKey) {
  EXPECT_EQ(world_error(R"(, "magnetc_zones": [])"),
            "x.json: magnetc_zones: unknown key (known: name, walls, circles, starts, route, goal, laps, friction, floors, "
            "magnetic_zones)");
  EXPECT_EQ(world_error(R"(, "magnetic_zones": [[4,4,15]])"),
            "x.json: magnetic_zones[0]: expected 4 numbers [x,y,offset_deg,radius_m], got 3");
  EXPECT_EQ(world_error(R"(, "magnetic_zones": [[4,4,15,0]])"), "x.json: magnetic_zones[0][3]: radius must be > 0, got 0");
  EXPECT_EQ(world_error(R"(, "floors": [[1,1,3,3,0]])"),
            "x.json: floors[0][4]: tyre friction coefficient must be in (0, 2], got 0");
  EXPECT_EQ(world_error(R"(, "floors": [[3,1,1,3,0.5]])"),
            "x.json: floors[0]: expected x1 < x2 and y1 < y2 (the lower-left corner first)");
  EXPECT_EQ(world_error(R"(, "friction": "high")"), "x.json: friction: expected a number, got a string");
}

TEST(Options, BadEchoAndTractionSettingsNameTheField) {
  sim::SimOptions o;
  o.echo.critical_angle_deg = 95.0;
  auto r = sim::validate(sim::BodySpec{}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "sim.echo.critical_angle_deg: must be in (0, 90), got 95");
  o = {};
  o.traction.friction_coefficient = -0.1;
  r = sim::validate(sim::BodySpec{}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("sim.traction.friction_coefficient: ", 0), 0u);
}

}  // namespace
