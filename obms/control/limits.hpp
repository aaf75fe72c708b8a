#pragma once
// Motion limits applied to every wheel command, whatever mode produced it
// (DESIGN.md safety rules): a speed clip and an acceleration slew limit.
// Pure arithmetic; never allocates.

#include "hal/robot.hpp"

namespace obms {

class MotionLimiter {
 public:
  /// Limits [rad/s] and [rad/s^2]; enabled = false passes commands through
  /// (still clipped to the robot's own max_wheel_speed_rad_s).
  MotionLimiter(bool enabled, double max_speed_rad_s, double max_accel_rad_s2, double robot_max_rad_s) noexcept;

  /// The command to write this tick for `target`, `period_s` after the last.
  [[nodiscard]] hal::WheelCommand apply(const hal::WheelCommand& target, double period_s) noexcept;
  /// The operator's command through the same clip and slew limit, from a
  /// twin state that only the operator's commands move: what the wheels
  /// would get from `operator_target` alone, without a teaching
  /// perturbation. This is the learning target (proto/PROTOCOL.md,
  /// "What the network learns"). Call it before apply() on the same tick or
  /// write; an apply() with no follow() since the last one sets the twin to
  /// the wheels' command, so an operator who takes over from the network
  /// slews from what the wheels have. Without a perturbation the twin equals
  /// apply()'s result bit for bit.
  [[nodiscard]] hal::WheelCommand follow(const hal::WheelCommand& operator_target, double period_s) noexcept;
  /// Forgets the previous command: after a stop the wheels are at zero.
  void reset() noexcept {
    last_ = {};
    twin_ = {};
    followed_ = false;
  }
  /// The speed limit in force [rad/s].
  [[nodiscard]] double max_speed_rad_s() const noexcept { return max_speed_; }
  /// The acceleration limit [rad/s^2] (infinite when disabled).
  [[nodiscard]] double max_accel_rad_s2() const noexcept { return max_accel_; }

 private:
  double max_speed_;
  double max_accel_;
  hal::WheelCommand last_{};
  hal::WheelCommand twin_{};  // follow()'s state
  bool followed_ = false;     // follow() ran since the last apply()
};

}  // namespace obms
