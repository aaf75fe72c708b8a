#pragma once
// Reading the robot description and the simulator's options from TOML
// tables (obms passes its [robot] and [sim] sections). Every key is
// optional and defaults to the paper's robot; unknown keys are errors (a
// typo must not silently fall back to a default). Read with
// common::TomlTable; errors are values with code "bad_config" and read
// "<source>: <prefix>.<key>: <what is wrong>", or for a key not listed below
// "<source>: [<prefix>] unknown key '<key>' (known: ...)".
//
// [robot] keys (units in the names):
//   mass_kg, body_radius_m, wheel_radius_m, wheel_base_m,
//   max_wheel_speed_rad_s, encoder_ticks_per_rev (integer),
//   sonar_ping_interval_s, has_compass (bool), has_caster_sensor (bool),
//   sonar_angles_deg = [-90, -60, -30, 0, 30, 60, 90]  with the shared
//   sonar_half_angle_deg, sonar_min_range_m, sonar_max_range_m, or instead
//   [[robot.sonars]] tables {angle_deg, half_angle_deg, min_range_m, max_range_m},
//   [[robot.extra_sensors]] tables {name, unit}.
// [sim] keys:
//   world (string path, as written; empty when absent), seed (integer >= 0),
//   start (integer index into the world's starts), physics_rate_hz,
//   noise_scale, body_inertia_kg_m2, rolling_resistance, caster_offset_m,
//   caster_trail_m, scm_sample_period_s, bumper_count (integer 1..8),
//   contact_margin_m,
//   [sim.motor] stall_torque_nm, no_load_speed_rad_s, max_torque_nm, rotor_inertia_kg_m2
//   [sim.pid]   rate_hz, kp, ki, kd, speed_window_s
//   [sim.noise] sonar_sigma_m, sonar_sigma_fraction, sonar_dropout_probability,
//               compass_sigma_deg, caster_sigma_deg
// The meaning of each is documented on sim::BodySpec / sim::SimOptions.

#include <cstdint>
#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "sim/simulation.hpp"

namespace hal::config {

/// The [sim] section.
struct SimSettings {
  std::string world_file;   ///< "world": path of the world JSON ("" when not given)
  std::uint64_t seed = 1;   ///< "seed": noise seed
  std::size_t start = 0;    ///< "start": index into the world's starts
  sim::SimOptions options;  ///< everything else
};

/// Parses a [robot] table into a description and checks it (positive sizes,
/// wheels inside the body, at most kMaxSonars sonars, half angles in (0, 90)...).
common::Result<RobotDescription> parse_robot(const toml::table& table, std::string_view source,
                                             std::string_view prefix = "robot");
/// Parses a [sim] table and checks the options against `description`.
common::Result<SimSettings> parse_sim(const toml::table& table, std::string_view source,
                                      const RobotDescription& description = {}, std::string_view prefix = "sim");

}  // namespace hal::config
