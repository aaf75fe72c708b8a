#include "hal/config/robot_config.hpp"

#include <cmath>
#include <initializer_list>
#include <string_view>
#include <vector>
#include <limits>

#include "common/toml_reader.hpp"
#include "hal/sim/sim_robot.hpp"

namespace hal::config {

namespace {

using common::NumberRange;
using common::TomlTable;

// Every key of a [robot] table; sonar_* cone keys apply to sonar_angles_deg.
const std::vector<std::string_view> kRobotKeys = {
    "mass_kg", "body_radius_m", "wheel_radius_m", "wheel_base_m", "max_wheel_speed_rad_s", "encoder_ticks_per_rev",
    "sonar_ping_interval_s", "has_compass", "has_caster_sensor", "sonar_half_angle_deg", "sonar_min_range_m",
    "sonar_max_range_m", "sonar_angles_deg", "sonars", "extra_sensors"};
const std::vector<std::string_view> kSimKeys = {
    "world", "seed", "start", "physics_rate_hz", "noise_scale", "body_inertia_kg_m2", "rolling_resistance",
    "caster_offset_m", "caster_trail_m", "scm_sample_period_s", "bumper_count", "contact_margin_m",
    "motor", "pid", "noise", "wheel_error", "realistic", "echo", "traction", "battery"};


// Maps sim::validate's field names ("robot.x", "sim.x") onto the caller's
// prefixes and source file.
common::Error checked(const common::Error& e, std::string_view source, std::string_view robot_prefix,
                      std::string_view sim_prefix) {
  std::string msg = e.message;
  if (msg.rfind("robot.", 0) == 0) msg = std::string(robot_prefix) + msg.substr(5);
  else if (msg.rfind("sim.", 0) == 0) msg = std::string(sim_prefix) + msg.substr(3);
  return common::fail("bad_config", std::string(source) + ": " + msg);
}

}  // namespace

common::Result<RobotDescription> parse_robot(const toml::table& table, std::string_view source,
                                             std::string_view prefix) {
  RobotDescription d;
  const TomlTable r(table, {std::string(source)}, std::string(prefix));
  COMMON_TRY(r.only(kRobotKeys));
  COMMON_TRY(r.get("mass_kg", d.mass_kg));
  COMMON_TRY(r.get("body_radius_m", d.body_radius_m));
  COMMON_TRY(r.get("wheel_radius_m", d.wheel_radius_m));
  COMMON_TRY(r.get("wheel_base_m", d.wheel_base_m));
  COMMON_TRY(r.get("max_wheel_speed_rad_s", d.max_wheel_speed_rad_s));
  COMMON_TRY(r.get("encoder_ticks_per_rev", d.encoder_ticks_per_rev, 1, 1 << 30));
  COMMON_TRY(r.get("sonar_ping_interval_s", d.sonar_ping_interval_s));
  COMMON_TRY(r.get("has_compass", d.has_compass));
  COMMON_TRY(r.get("has_caster_sensor", d.has_caster_sensor));

  // Shared cone parameters for the sonar_angles_deg form.
  SonarSpec shared;
  COMMON_TRY(r.get("sonar_half_angle_deg", shared.half_angle_deg));
  COMMON_TRY(r.get("sonar_min_range_m", shared.min_range_m));
  COMMON_TRY(r.get("sonar_max_range_m", shared.max_range_m));
  const bool angles = r.contains("sonar_angles_deg");
  const bool tables = r.contains("sonars");
  if (angles && tables) return r.error("sonars", "give either sonar_angles_deg or [[" + r.field("sonars") + "]], not both");
  if (tables && (r.contains("sonar_half_angle_deg") || r.contains("sonar_min_range_m") ||
                 r.contains("sonar_max_range_m")))
    return r.error("sonars", "the shared sonar_* cone keys apply only with sonar_angles_deg; set them in each [[" +
                                 r.field("sonars") + "]]");
  if (angles) {
    COMMON_TRY_VAR(a, r.array("sonar_angles_deg"));
    d.sonars.clear();
    for (std::size_t i = 0; i < (*a)->size(); ++i) {
      const toml::node& n = (**a)[i];
      if (!n.is_number())
        return r.error("sonar_angles_deg[" + std::to_string(i) + "]",
                       "expected a number, got " + common::toml_type_name(n));
      SonarSpec s = shared;
      s.angle_deg = n.value<double>().value_or(0.0);
      d.sonars.push_back(s);
    }
  } else if (tables) {
    COMMON_TRY_VAR(list, r.tables("sonars"));
    d.sonars.clear();
    for (const TomlTable& s : *list) {
      SonarSpec spec;
      COMMON_TRY(s.only({"angle_deg", "half_angle_deg", "min_range_m", "max_range_m"}));
      COMMON_TRY(s.require("angle_deg"));
      COMMON_TRY(s.get("angle_deg", spec.angle_deg));
      COMMON_TRY(s.get("half_angle_deg", spec.half_angle_deg));
      COMMON_TRY(s.get("min_range_m", spec.min_range_m));
      COMMON_TRY(s.get("max_range_m", spec.max_range_m));
      d.sonars.push_back(spec);
    }
  } else {
    for (auto& s : d.sonars) {
      const double angle = s.angle_deg;
      s = shared;
      s.angle_deg = angle;
    }
  }

  COMMON_TRY_VAR(extras, r.tables("extra_sensors"));
  for (const TomlTable& s : *extras) {
    ExtraSensorSpec e;
    COMMON_TRY(s.only({"name", "unit"}));
    COMMON_TRY(s.get_required("name", e.name));
    COMMON_TRY(s.get("unit", e.unit));
    d.extra_sensors.push_back(e);
  }
  if (d.extra_sensors.size() > kMaxExtraSensors)
    return r.error("extra_sensors", "at most " + std::to_string(kMaxExtraSensors) + " sensors");
  if (auto v = sim::validate(to_body_spec(d), sim::SimOptions{}); !v) return checked(v.error(), source, prefix, "sim");
  return d;
}

common::Result<SimSettings> parse_sim(const toml::table& table, std::string_view source,
                                      const RobotDescription& description, std::string_view prefix) {
  SimSettings out;
  sim::SimOptions& o = out.options;
  const TomlTable r(table, {std::string(source)}, std::string(prefix));
  COMMON_TRY(r.only(kSimKeys));
  COMMON_TRY(r.get("world", out.world_file));
  COMMON_TRY(r.get("seed", out.seed, 0, std::numeric_limits<std::int64_t>::max()));
  COMMON_TRY(r.get("start", out.start, 0, 1000000));
  COMMON_TRY(r.get("physics_rate_hz", o.physics_rate_hz));
  COMMON_TRY(r.get("noise_scale", o.noise_scale));
  COMMON_TRY(r.get("body_inertia_kg_m2", o.body_inertia_kg_m2));
  COMMON_TRY(r.get("rolling_resistance", o.rolling_resistance));
  COMMON_TRY(r.get("caster_offset_m", o.caster_offset_m));
  COMMON_TRY(r.get("caster_trail_m", o.caster_trail_m));
  COMMON_TRY(r.get("scm_sample_period_s", o.scm_sample_period_s));
  COMMON_TRY(r.get("bumper_count", o.bumper_count, 1, 8));
  COMMON_TRY(r.get("contact_margin_m", o.contact_margin_m));
  // The "realistic sensors" switch sets its defaults first, so that the
  // [echo] and [traction] values below override single settings of it.
  bool realistic = false;
  COMMON_TRY(r.get("realistic", realistic));
  if (realistic) sim::make_realistic(o);

  const auto section = [&](const char* key, std::initializer_list<std::string_view> keys,
                           auto&& read) -> common::Result<void> {
    COMMON_TRY_VAR(s, r.table(key));
    if (auto known = s->only(keys); !known) return known;
    return read(*s);
  };
  COMMON_TRY(section("motor", {"stall_torque_nm", "no_load_speed_rad_s", "max_torque_nm", "rotor_inertia_kg_m2"},
                   [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("stall_torque_nm", o.motor.stall_torque_nm));
    COMMON_TRY(s.get("no_load_speed_rad_s", o.motor.no_load_speed_rad_s));
    COMMON_TRY(s.get("max_torque_nm", o.motor.max_torque_nm));
    COMMON_TRY(s.get("rotor_inertia_kg_m2", o.motor.rotor_inertia_kg_m2));
    return {};
  }));
  COMMON_TRY(section("pid", {"rate_hz", "kp", "ki", "kd", "speed_window_s"}, [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("rate_hz", o.pid.rate_hz));
    COMMON_TRY(s.get("kp", o.pid.kp));
    COMMON_TRY(s.get("ki", o.pid.ki));
    COMMON_TRY(s.get("kd", o.pid.kd));
    COMMON_TRY(s.get("speed_window_s", o.pid.speed_window_s));
    return {};
  }));
  COMMON_TRY(section("noise",
                   {"sonar_sigma_m", "sonar_sigma_fraction", "sonar_dropout_probability", "compass_sigma_deg",
                    "caster_sigma_deg"},
                   [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("sonar_sigma_m", o.noise.sonar_sigma_m));
    COMMON_TRY(s.get("sonar_sigma_fraction", o.noise.sonar_sigma_fraction));
    COMMON_TRY(s.get("sonar_dropout_probability", o.noise.sonar_dropout_probability));
    COMMON_TRY(s.get("compass_sigma_deg", o.noise.compass_sigma_deg));
    COMMON_TRY(s.get("caster_sigma_deg", o.noise.caster_sigma_deg));
    return {};
  }));
  COMMON_TRY(section("wheel_error", {"left_radius_fraction", "right_radius_fraction", "base_fraction"},
                     [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("left_radius_fraction", o.wheel_error.left_radius_fraction));
    COMMON_TRY(s.get("right_radius_fraction", o.wheel_error.right_radius_fraction));
    COMMON_TRY(s.get("base_fraction", o.wheel_error.base_fraction));
    return {};
  }));
  COMMON_TRY(section("echo", {"enabled", "critical_angle_deg", "edge_range_m", "crosstalk_probability"},
                     [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("enabled", o.echo.enabled));
    COMMON_TRY(s.get("critical_angle_deg", o.echo.critical_angle_deg));
    COMMON_TRY(s.get("edge_range_m", o.echo.edge_range_m));
    COMMON_TRY(s.get("crosstalk_probability", o.echo.crosstalk_probability));
    return {};
  }));
  COMMON_TRY(section("traction", {"friction_coefficient", "drive_load_fraction"},
                     [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("friction_coefficient", o.traction.friction_coefficient));
    COMMON_TRY(s.get("drive_load_fraction", o.traction.drive_load_fraction));
    return {};
  }));
  COMMON_TRY(section("battery",
                     {"enabled", "cells_in_series", "capacity_ah", "initial_charge_fraction", "internal_resistance_ohm",
                      "base_load_w", "drive_efficiency", "copper_loss_w_per_nm2", "ambient_c", "heat_capacity_j_per_k",
                      "cooling_w_per_k"},
                     [&](const TomlTable& s) -> common::Result<void> {
    COMMON_TRY(s.get("enabled", o.battery.enabled));
    COMMON_TRY(s.get("cells_in_series", o.battery.cells_in_series, 1, 16));
    COMMON_TRY(s.get("capacity_ah", o.battery.capacity_ah));
    COMMON_TRY(s.get("initial_charge_fraction", o.battery.initial_charge_fraction));
    COMMON_TRY(s.get("internal_resistance_ohm", o.battery.internal_resistance_ohm));
    COMMON_TRY(s.get("base_load_w", o.battery.base_load_w));
    COMMON_TRY(s.get("drive_efficiency", o.battery.drive_efficiency));
    COMMON_TRY(s.get("copper_loss_w_per_nm2", o.battery.copper_loss_w_per_nm2));
    COMMON_TRY(s.get("ambient_c", o.battery.ambient_c));
    COMMON_TRY(s.get("heat_capacity_j_per_k", o.battery.heat_capacity_j_per_k));
    COMMON_TRY(s.get("cooling_w_per_k", o.battery.cooling_w_per_k));
    return {};
  }));
  if (auto v = sim::validate(to_body_spec(description), o); !v) return checked(v.error(), source, "robot", prefix);
  return out;
}

}  // namespace hal::config
