// hal/config: [robot] and [sim] TOML sections into a RobotDescription and
// sim options, with errors naming the file and key.

#include <string>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "hal/config/robot_config.hpp"

namespace {

toml::table parse(std::string_view text) { return toml::parse(text); }

std::string robot_error(std::string_view text) {
  auto r = hal::config::parse_robot(parse(text), "obms.toml");
  EXPECT_FALSE(r.ok()) << text;
  if (r.ok()) return "";
  EXPECT_EQ(r.error().code, "bad_config");
  return r.error().message;
}

std::string sim_error(std::string_view text) {
  auto r = hal::config::parse_sim(parse(text), "obms.toml");
  EXPECT_FALSE(r.ok()) << text;
  return r.ok() ? "" : r.error().message;
}

TEST(RobotConfig, EmptyTableIsThePapersRobot) {
  auto r = hal::config::parse_robot(toml::table{}, "obms.toml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mass_kg, 40.0);
  EXPECT_EQ(r->body_radius_m, 0.25);
  ASSERT_EQ(r->sonars.size(), 7u);
  EXPECT_EQ(r->sonars[0].angle_deg, -90.0);
  EXPECT_EQ(r->sonars[6].angle_deg, 90.0);
}

TEST(RobotConfig, KeysSetTheDescription) {
  auto r = hal::config::parse_robot(parse(R"(
    wheel_radius_m = 0.1
    wheel_base_m = 0.42
    mass_kg = 35          # integers are fine for numbers
    encoder_ticks_per_rev = 1024
    has_compass = false
    sonar_angles_deg = [-45, 0, 45]
    sonar_half_angle_deg = 12.5
    sonar_max_range_m = 4.0
    [[extra_sensors]]
    name = "srf08_rear"
    unit = "m"
  )"), "obms.toml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->wheel_radius_m, 0.1);
  EXPECT_EQ(r->wheel_base_m, 0.42);
  EXPECT_EQ(r->mass_kg, 35.0);
  EXPECT_EQ(r->encoder_ticks_per_rev, 1024u);
  EXPECT_FALSE(r->has_compass);
  ASSERT_EQ(r->sonars.size(), 3u);
  EXPECT_EQ(r->sonars[2].angle_deg, 45.0);
  EXPECT_EQ(r->sonars[2].half_angle_deg, 12.5);
  EXPECT_EQ(r->sonars[2].max_range_m, 4.0);
  EXPECT_EQ(r->sonars[2].min_range_m, 0.10);
  ASSERT_EQ(r->extra_sensors.size(), 1u);
  EXPECT_EQ(r->extra_sensors[0].name, "srf08_rear");
}

TEST(RobotConfig, PerSonarTables) {
  auto r = hal::config::parse_robot(parse(R"(
    [[sonars]]
    angle_deg = 0
    [[sonars]]
    angle_deg = 180
    half_angle_deg = 20
  )"), "obms.toml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->sonars.size(), 2u);
  EXPECT_EQ(r->sonars[1].angle_deg, 180.0);
  EXPECT_EQ(r->sonars[1].half_angle_deg, 20.0);
  EXPECT_EQ(r->sonars[0].half_angle_deg, 15.0);
}

TEST(RobotConfig, ErrorsNameTheKey) {
  EXPECT_EQ(robot_error("wheel_radius_m = \"big\""), "obms.toml: robot.wheel_radius_m: expected a number, got a string");
  // The known keys are listed after the key (the full list: kRobotKeys).
  EXPECT_EQ(robot_error("whee_radius_m = 0.1").rfind("obms.toml: [robot] unknown key 'whee_radius_m' (known: mass_kg, ", 0),
            0u);
  EXPECT_EQ(robot_error("encoder_ticks_per_rev = 0"),
            "obms.toml: robot.encoder_ticks_per_rev: expected an integer in 1..1073741824, got 0");
  EXPECT_EQ(robot_error("wheel_base_m = 0.9").rfind("obms.toml: robot.wheel_base_m: wheels must fit", 0), 0u);
  EXPECT_EQ(robot_error("sonar_angles_deg = [0, \"x\"]"),
            "obms.toml: robot.sonar_angles_deg[1]: expected a number, got a string");
  EXPECT_EQ(robot_error("sonar_half_angle_deg = 90").rfind("obms.toml: robot.sonars[0].half_angle_deg: must be in (0, 90)", 0),
            0u);
  EXPECT_EQ(robot_error("[[sonars]]\nangle_deg = 0\nrange = 3"),
            "obms.toml: [robot.sonars[0]] unknown key 'range' (known: angle_deg, half_angle_deg, min_range_m, max_range_m)");
  EXPECT_EQ(robot_error("[[sonars]]\nhalf_angle_deg = 10"), "obms.toml: [robot.sonars[0]] missing required key 'angle_deg'");
  EXPECT_EQ(robot_error("has_compass = 1"), "obms.toml: robot.has_compass: expected true or false, got an integer");
  EXPECT_EQ(robot_error("mass_kg = nan"), "obms.toml: robot.mass_kg: number is not finite");
  EXPECT_EQ(robot_error("mass_kg = -4").rfind("obms.toml: robot.mass_kg: must be a finite number > 0", 0), 0u);
}

TEST(SimConfig, KeysAndSubTables) {
  auto s = hal::config::parse_sim(parse(R"(
    world = "etc/worlds/obstacle.json"
    seed = 42
    start = 2
    noise_scale = 0.5
    [motor]
    max_torque_nm = 2.5
    [pid]
    kp = 0.8
    [noise]
    sonar_dropout_probability = 0.1
  )"), "obms.toml");
  ASSERT_TRUE(s.ok()) << s.error().message;
  EXPECT_EQ(s->world_file, "etc/worlds/obstacle.json");
  EXPECT_EQ(s->seed, 42u);
  EXPECT_EQ(s->start, 2u);
  EXPECT_EQ(s->options.noise_scale, 0.5);
  EXPECT_EQ(s->options.motor.max_torque_nm, 2.5);
  EXPECT_EQ(s->options.pid.kp, 0.8);
  EXPECT_EQ(s->options.noise.sonar_dropout_probability, 0.1);
  EXPECT_EQ(s->options.physics_rate_hz, 1000.0);  // untouched defaults
}

TEST(SimConfig, ErrorsNameTheKey) {
  EXPECT_EQ(sim_error("[pid]\nkq = 1"),
            "obms.toml: [sim.pid] unknown key 'kq' (known: rate_hz, kp, ki, kd, speed_window_s)");
  EXPECT_EQ(sim_error("motor = 3"), "obms.toml: sim.motor: expected a table, got an integer");
  EXPECT_EQ(sim_error("seed = -1").rfind("obms.toml: sim.seed: expected an integer in 0..", 0), 0u);
  EXPECT_EQ(sim_error("[noise]\nsonar_dropout_probability = 1.5"),
            "obms.toml: sim.noise.sonar_dropout_probability: must be <= 1, got 1.5");
  EXPECT_EQ(sim_error("[pid]\nrate_hz = 300").rfind("obms.toml: sim.pid.rate_hz:", 0), 0u);
  EXPECT_EQ(sim_error("world = 3"), "obms.toml: sim.world: expected a string, got an integer");
}

TEST(SimConfig, RealisticSwitchesOnEveryEffectAtItsDefaultsAndTablesOverrideIt) {
  auto off = hal::config::parse_sim(toml::table{}, "obms.toml");
  ASSERT_TRUE(off.ok());
  EXPECT_FALSE(off->options.echo.enabled);  // the committed figures' model
  EXPECT_EQ(off->options.traction.friction_coefficient, 0.0);
  auto on = hal::config::parse_sim(parse("realistic = true"), "obms.toml");
  ASSERT_TRUE(on.ok()) << on.error().message;
  EXPECT_TRUE(on->options.echo.enabled);
  EXPECT_EQ(on->options.echo.critical_angle_deg, 27.5);
  EXPECT_EQ(on->options.echo.crosstalk_probability, sim::kRealisticCrosstalkProbability);
  EXPECT_EQ(on->options.traction.friction_coefficient, sim::kRealisticFrictionCoefficient);
  auto mixed = hal::config::parse_sim(parse("realistic = true\n[echo]\ncrosstalk_probability = 0\n[traction]\nfriction_coefficient = 0.7"),
                                      "obms.toml");
  ASSERT_TRUE(mixed.ok()) << mixed.error().message;
  EXPECT_TRUE(mixed->options.echo.enabled);
  EXPECT_EQ(mixed->options.echo.crosstalk_probability, 0.0);
  EXPECT_EQ(mixed->options.traction.friction_coefficient, 0.7);
}

TEST(SimConfig, EchoAndTractionErrorsNameTheKey) {
  EXPECT_EQ(sim_error("[echo]\ncritical_angl_deg = 20"),
            "obms.toml: [sim.echo] unknown key 'critical_angl_deg' (known: enabled, critical_angle_deg, edge_range_m, "
            "crosstalk_probability)");
  EXPECT_EQ(sim_error("[traction]\nfriction_coefficient = 3"),
            "obms.toml: sim.traction.friction_coefficient: must be in [0, 2] (0 = no traction limit), got 3");
  EXPECT_EQ(sim_error("realistic = 1"), "obms.toml: sim.realistic: expected true or false, got an integer");
}

}  // namespace
