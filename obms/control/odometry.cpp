#include "obms/control/odometry.hpp"

#include <cmath>
#include <cstdlib>
#include <numbers>

namespace obms {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Twice the motor limit plus two counts of quantisation: a wheel measured a
// little over its limit (a push downhill) is still believed; counts that
// imply twice the limit are a reset or garbage, not motion.
constexpr double kPlausibleSpeedFactor = 2.0;
constexpr double kQuantisationTicks = 2.0;

}  // namespace

Odometry::Odometry(const hal::RobotDescription& description, const OdometryOptions& options) noexcept
    : geometry_{description.wheel_radius_m, description.wheel_base_m},
      rad_per_tick_(2.0 * std::numbers::pi / static_cast<double>(description.encoder_ticks_per_rev)),
      max_wheel_speed_rad_s_(description.max_wheel_speed_rad_s),
      fuse_compass_(options.fuse_compass && description.has_compass),
      time_constant_s_(options.compass_time_constant_s) {}

void Odometry::reset(const common::diff_drive::Pose& pose) noexcept {
  pose_ = pose;
  pose_.heading_rad = std::remainder(pose.heading_rad, 2.0 * std::numbers::pi);
  heading_set_ = true;
  // The reference stays: the next update counts from the last frame's
  // encoders, and only motion after the reset is added.
}

void Odometry::update(const hal::SensorFrame& frame) noexcept {
  const double compass_rad = frame.compass_heading_deg * kDegToRad;
  if (!have_reference_) {
    have_reference_ = true;
    last_ticks_ = frame.encoder_ticks;
    last_t_ = frame.t;
    // Without a reset the heading starts as the compass says (the world
    // frame), so a robot started facing north is not taken to face +x.
    if (fuse_compass_ && !heading_set_) pose_.heading_rad = compass_rad;
    return;
  }
  const double dt_s = std::max(0.0, common::to_seconds(frame.t - last_t_));
  const double limit_ticks = kPlausibleSpeedFactor * max_wheel_speed_rad_s_ * dt_s / rad_per_tick_ + kQuantisationTicks;
  const std::int64_t dl = frame.encoder_ticks[0] - last_ticks_[0];
  const std::int64_t dr = frame.encoder_ticks[1] - last_ticks_[1];
  last_ticks_ = frame.encoder_ticks;
  last_t_ = frame.t;
  if (static_cast<double>(std::llabs(dl)) > limit_ticks || static_cast<double>(std::llabs(dr)) > limit_ticks) {
    ++rejected_steps_;
    return;
  }
  const double left_rad = static_cast<double>(dl) * rad_per_tick_;
  const double right_rad = static_cast<double>(dr) * rad_per_tick_;
  pose_ = common::diff_drive::integrate_wheels(pose_, left_rad, right_rad, geometry_);
  distance_m_ += std::abs(geometry_.wheel_radius_m * (left_rad + right_rad) / 2.0);
  if (fuse_compass_ && dt_s > 0.0) {
    // The shortest way round: from 179 deg to -179 deg is 2 deg, not 358.
    const double error_rad = std::remainder(compass_rad - pose_.heading_rad, 2.0 * std::numbers::pi);
    const double gain = dt_s / (time_constant_s_ + dt_s);
    pose_.heading_rad = std::remainder(pose_.heading_rad + gain * error_rad, 2.0 * std::numbers::pi);
  }
}

}  // namespace obms
