#include "rcss/teleop_mapping.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/diff_drive.hpp"

namespace rcss {
namespace {

std::string field_error(const char* field, double value, const char* rule) {
  std::ostringstream out;
  out << field << " = " << value << " is out of range: " << rule;
  return out.str();
}

double clamp_unit(double v) noexcept {
  if (std::isnan(v)) return 0.0;  // a garbage axis means "no motion"
  return std::clamp(v, -1.0, 1.0);
}

}  // namespace

common::Result<void> validate(const TeleopConfig& c) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(c.geometry.wheel_radius_m))
    return common::fail("config", field_error("wheel_radius_m", c.geometry.wheel_radius_m, "must be > 0"));
  if (!positive(c.geometry.wheel_base_m))
    return common::fail("config", field_error("wheel_base_m", c.geometry.wheel_base_m, "must be > 0"));
  if (!positive(c.limits.max_linear_m_s))
    return common::fail("config", field_error("max_linear_m_s", c.limits.max_linear_m_s, "must be > 0"));
  if (!positive(c.limits.max_angular_rad_s))
    return common::fail("config", field_error("max_angular_rad_s", c.limits.max_angular_rad_s, "must be > 0"));
  if (!positive(c.limits.max_wheel_rad_s))
    return common::fail("config", field_error("max_wheel_rad_s", c.limits.max_wheel_rad_s, "must be > 0"));
  if (!(c.shaping.deadzone >= 0.0 && c.shaping.deadzone < 1.0))
    return common::fail("config", field_error("deadzone", c.shaping.deadzone, "must be in [0, 1)"));
  if (!(c.shaping.expo >= 0.0 && c.shaping.expo <= 1.0))
    return common::fail("config", field_error("expo", c.shaping.expo, "must be in [0, 1]"));
  return {};
}

TeleopMapping::TeleopMapping(const TeleopConfig& config) noexcept : config_(config) {
  config_.shaping.deadzone = std::clamp(config_.shaping.deadzone, 0.0, 0.99);
  config_.shaping.expo = std::clamp(config_.shaping.expo, 0.0, 1.0);
}

double TeleopMapping::shape(double axis) const noexcept {
  const double s = clamp_unit(axis);
  const double d = config_.shaping.deadzone;
  const double magnitude = std::abs(s);
  if (magnitude <= d) return 0.0;
  const double x = std::copysign((magnitude - d) / (1.0 - d), s);
  const double e = config_.shaping.expo;
  return (1.0 - e) * x + e * x * x * x;
}

bool TeleopMapping::is_neutral(const StickState& stick) const noexcept {
  return shape(stick.linear) == 0.0 && shape(stick.angular) == 0.0;
}

Twist TeleopMapping::to_twist(const StickState& stick) const noexcept {
  return Twist{shape(stick.linear) * config_.limits.max_linear_m_s,
               shape(stick.angular) * config_.limits.max_angular_rad_s};
}

WheelCommand TeleopMapping::to_wheels(const Twist& twist) const noexcept {
  WheelCommand w = twist_to_wheels(twist, config_.geometry);
  const double largest = std::max(std::abs(w.left_rad_s), std::abs(w.right_rad_s));
  const double limit = config_.limits.max_wheel_rad_s;
  if (largest > limit) {
    const double k = limit / largest;
    w.left_rad_s *= k;
    w.right_rad_s *= k;
  }
  // -0.0 would print as "-0" in telemetry and logs; make zero plain.
  if (w.left_rad_s == 0.0) w.left_rad_s = 0.0;
  if (w.right_rad_s == 0.0) w.right_rad_s = 0.0;
  return w;
}

WheelCommand TeleopMapping::map(const StickState& stick) const noexcept {
  if (!stick.deadman) return WheelCommand{};
  return to_wheels(to_twist(stick));
}

WheelCommand twist_to_wheels(const Twist& twist, const DriveGeometry& g) noexcept {
  const auto w = common::diff_drive::wheel_speeds(twist, g);
  return WheelCommand{w[0], w[1]};
}

Twist wheels_to_twist(const WheelCommand& w, const DriveGeometry& g) noexcept {
  return common::diff_drive::body_twist(w.left_rad_s, w.right_rad_s, g);
}

}  // namespace rcss
