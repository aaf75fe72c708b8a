#pragma once
// Shared by the store tests and the crash-test child: a deterministic sample
// for every tick (so a row read back can be checked against what must have
// been written), and a field-by-field comparison. The tests' temporary
// directories are tests/support/temp_dir.hpp.

#include <cmath>
#include <cstring>
#include <string>

#include "store/codec.hpp"
#include "store/sample.hpp"

namespace store_test {

/// Control period of the generated samples [ns] (1 kHz).
inline constexpr std::int64_t kPeriodNs = 1'000'000;

/// The sample for `tick`: every field depends on the tick, optional fields
/// come and go, values are not round decimals (so text formats are tested).
inline store::Sample make_sample(std::uint64_t tick) {
  store::Sample s;
  const double k = static_cast<double>(tick);
  s.tick = tick;
  s.mode = store::codec::make_mode((tick / 100) % 2 == 0 ? "teleop" : "autonomous");
  s.learning = tick % 2 == 0;
  hal::SensorFrame& f = s.frame;
  f.t = common::Duration(static_cast<std::int64_t>(tick) * kPeriodNs);
  f.sonar_count = 7;
  for (std::size_t i = 0; i < 7; ++i) f.sonar_range_m[i] = 0.1 + std::fmod(k * 0.0137 + static_cast<double>(i) / 3.0, 2.9);
  f.compass_heading_deg = std::fmod(k * 0.7, 360.0) - 179.9;
  f.caster_angle_deg = std::sin(k / 17.0) * 30.0;
  f.encoder_ticks = {static_cast<std::int64_t>(tick) * 3, -static_cast<std::int64_t>(tick) * 2};
  f.wheel_speed_rad_s = {std::cos(k / 11.0) * 4.0, std::sin(k / 13.0) * 4.0};
  f.bumper_bits = static_cast<std::uint8_t>(tick % 5 == 0 ? 0x3 : 0);
  f.estop = tick % 50 == 49;
  f.health.motor_board_ok = tick % 7 != 0;
  f.health.sensor_board_ok = tick % 11 != 0;
  f.health.bad_frames = static_cast<std::uint32_t>(tick / 3);
  f.health.timeouts = static_cast<std::uint32_t>(tick / 5);
  f.extra_count = tick % 4 == 0 ? 0 : 2;
  f.extra[0] = k / 7.0;
  f.extra[1] = -k / 9.0;
  if (tick % 3 != 0) f.truth = hal::Pose2D{k * 0.001, -k * 0.002, std::fmod(k / 100.0, 6.28)};
  if (tick % 2 == 0) s.operator_cmd = hal::WheelCommand{std::sin(k / 5.0) * 3.0, std::cos(k / 5.0) * 3.0};
  s.wheel_cmd = {std::sin(k / 5.0) * 2.9, std::cos(k / 5.0) * 2.9};
  if (tick % 3 == 1) s.learner_out_rad_s = std::array<double, 2>{k / 1000.0, -k / 1000.0};
  s.units = static_cast<std::uint32_t>(tick / 10);
  if (tick % 4 != 1) s.pose = hal::Pose2D{k * 0.0011, k * 0.0007 - 0.5, std::fmod(k / 90.0, 6.28) - 3.1};
  // Schema 6: the battery, absent on some ticks, its temperature on others.
  if (tick % 6 != 5) {
    f.battery.present = true;
    f.battery.voltage_v = 13.2 - k * 1.3e-5;
    f.battery.current_a = 1.7 + std::sin(k / 7.0) * 0.9;
    f.battery.charge_fraction = 0.97 - k * 1.1e-6;
    if (tick % 3 == 0) f.battery.temperature_c = 24.5 + k / 3000.0;
  }
  return s;
}

/// True when both doubles have the same bits (NaN equals NaN).
inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b)); }

/// Every field of two samples, bit for bit; returns a description of the
/// first difference, empty when equal.
inline std::string sample_difference(const store::Sample& a, const store::Sample& b) {
  const hal::SensorFrame& fa = a.frame;
  const hal::SensorFrame& fb = b.frame;
  auto d = [](const char* what) { return std::string(what); };
  if (a.tick != b.tick) return d("tick");
  if (a.mode != b.mode) return d("mode");
  if (a.learning != b.learning) return d("learning");
  if (fa.t != fb.t) return d("frame.t");
  if (fa.sonar_count != fb.sonar_count) return d("sonar_count");
  for (std::size_t i = 0; i < fa.sonar_count; ++i) {
    if (!same_bits(fa.sonar_range_m[i], fb.sonar_range_m[i])) return "sonar " + std::to_string(i);
  }
  if (!same_bits(fa.compass_heading_deg, fb.compass_heading_deg)) return d("compass");
  if (!same_bits(fa.caster_angle_deg, fb.caster_angle_deg)) return d("caster");
  if (fa.encoder_ticks != fb.encoder_ticks) return d("encoders");
  for (std::size_t i = 0; i < 2; ++i) {
    if (!same_bits(fa.wheel_speed_rad_s[i], fb.wheel_speed_rad_s[i])) return d("wheel_speed");
  }
  if (fa.bumper_bits != fb.bumper_bits) return d("bumpers");
  if (fa.estop != fb.estop) return d("estop");
  if (fa.health.motor_board_ok != fb.health.motor_board_ok || fa.health.sensor_board_ok != fb.health.sensor_board_ok ||
      fa.health.bad_frames != fb.health.bad_frames || fa.health.timeouts != fb.health.timeouts) {
    return d("health");
  }
  if (fa.extra_count != fb.extra_count) return d("extra_count");
  for (std::size_t i = 0; i < fa.extra_count; ++i) {
    if (!same_bits(fa.extra[i], fb.extra[i])) return "extra " + std::to_string(i);
  }
  if (fa.truth.has_value() != fb.truth.has_value()) return d("truth presence");
  if (fa.truth && (!same_bits(fa.truth->x_m, fb.truth->x_m) || !same_bits(fa.truth->y_m, fb.truth->y_m) ||
                   !same_bits(fa.truth->heading_rad, fb.truth->heading_rad))) {
    return d("truth");
  }
  if (a.operator_cmd.has_value() != b.operator_cmd.has_value()) return d("operator_cmd presence");
  if (a.operator_cmd && (!same_bits(a.operator_cmd->left_rad_s, b.operator_cmd->left_rad_s) ||
                         !same_bits(a.operator_cmd->right_rad_s, b.operator_cmd->right_rad_s))) {
    return d("operator_cmd");
  }
  if (!same_bits(a.wheel_cmd.left_rad_s, b.wheel_cmd.left_rad_s) ||
      !same_bits(a.wheel_cmd.right_rad_s, b.wheel_cmd.right_rad_s)) {
    return d("wheel_cmd");
  }
  if (a.learner_out_rad_s.has_value() != b.learner_out_rad_s.has_value()) return d("learner presence");
  if (a.learner_out_rad_s && (!same_bits((*a.learner_out_rad_s)[0], (*b.learner_out_rad_s)[0]) ||
                              !same_bits((*a.learner_out_rad_s)[1], (*b.learner_out_rad_s)[1]))) {
    return d("learner_out");
  }
  if (a.units != b.units) return d("units");
  if (a.pose.has_value() != b.pose.has_value()) return d("pose presence");
  if (a.pose && (!same_bits(a.pose->x_m, b.pose->x_m) || !same_bits(a.pose->y_m, b.pose->y_m) ||
                 !same_bits(a.pose->heading_rad, b.pose->heading_rad))) {
    return d("pose");
  }
  if (a.episode != b.episode) return d("episode");
  if (fa.battery.present != fb.battery.present) return d("battery presence");
  if (fa.battery.present &&
      (!same_bits(fa.battery.voltage_v, fb.battery.voltage_v) || !same_bits(fa.battery.current_a, fb.battery.current_a) ||
       !same_bits(fa.battery.charge_fraction, fb.battery.charge_fraction))) {
    return d("battery");
  }
  if (fa.battery.temperature_c.has_value() != fb.battery.temperature_c.has_value()) return d("battery temperature presence");
  if (fa.battery.temperature_c && !same_bits(*fa.battery.temperature_c, *fb.battery.temperature_c)) {
    return d("battery temperature");
  }
  if (a.taught_cmd.has_value() != b.taught_cmd.has_value()) return d("taught_cmd presence");
  if (a.taught_cmd && (!same_bits(a.taught_cmd->left_rad_s, b.taught_cmd->left_rad_s) ||
                       !same_bits(a.taught_cmd->right_rad_s, b.taught_cmd->right_rad_s))) {
    return d("taught_cmd");
  }
  return {};
}

}  // namespace store_test
