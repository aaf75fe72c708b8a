#include "obms/control/limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace obms {

MotionLimiter::MotionLimiter(bool enabled, double max_speed_rad_s, double max_accel_rad_s2,
                             double robot_max_rad_s) noexcept
    : max_speed_(enabled ? std::min(max_speed_rad_s, robot_max_rad_s) : robot_max_rad_s),
      max_accel_(enabled ? max_accel_rad_s2 : std::numeric_limits<double>::infinity()) {}

namespace {
double limit_one(double target, double last, double max_speed, double max_step) {
  if (!std::isfinite(target)) target = 0.0;  // never pass NaN to a motor
  target = std::clamp(target, -max_speed, max_speed);
  return std::clamp(target, last - max_step, last + max_step);
}
}  // namespace

hal::WheelCommand MotionLimiter::apply(const hal::WheelCommand& target, double period_s) noexcept {
  const double step = max_accel_ * period_s;
  last_.left_rad_s = limit_one(target.left_rad_s, last_.left_rad_s, max_speed_, step);
  last_.right_rad_s = limit_one(target.right_rad_s, last_.right_rad_s, max_speed_, step);
  if (!followed_) twin_ = last_;
  followed_ = false;
  return last_;
}

hal::WheelCommand MotionLimiter::follow(const hal::WheelCommand& operator_target, double period_s) noexcept {
  const double step = max_accel_ * period_s;
  twin_.left_rad_s = limit_one(operator_target.left_rad_s, twin_.left_rad_s, max_speed_, step);
  twin_.right_rad_s = limit_one(operator_target.right_rad_s, twin_.right_rad_s, max_speed_, step);
  followed_ = true;
  return twin_;
}

}  // namespace obms
