#pragma once
// The operator's stick to the two wheel angular velocities: the one mapping
// every teleoperation path uses (rcss drive with a joystick or the keyboard,
// and the experiment runner's virtual operator), so a demonstration means the
// same wheel speeds whoever gives it. Pure math, no I/O, no state: map() may
// be called from any thread and never allocates or throws.
//
//   stick axis s in [-1, 1]
//     -> deadzone d:  0 if |s| <= d, else sign(s) * (|s| - d) / (1 - d)
//        (rescaled, so the output is continuous at the edge and reaches 1)
//     -> expo e:      y = (1 - e) * x + e * x^3   (finer control near centre)
//     -> twist:       v = y_lin * max_linear_m_s,  w = y_ang * max_angular_rad_s
//     -> wheels (differential drive, wheel radius r, wheel base b):
//            left  = (v - w * b / 2) / r,   right = (v + w * b / 2) / r
//     -> limit:       if max(|left|, |right|) > max_wheel_rad_s, both are
//                     scaled by the same factor (keeps the curvature)
//   no deadman held -> both wheels 0.

#include <string>

#include "common/diff_drive.hpp"
#include "common/result.hpp"

namespace rcss {

/// The operator's intent, normalised: what a joystick or the keyboard gives.
struct StickState {
  double linear = 0.0;   ///< [-1, 1] forward positive
  double angular = 0.0;  ///< [-1, 1] counter-clockwise (turn left) positive
  bool deadman = false;  ///< the enabling button is held: motion allowed
};

/// Body velocity of a differential-drive robot.
using Twist = common::diff_drive::BodyTwist;

/// Wheel angular velocity setpoints, as the protocol's drive command carries them.
struct WheelCommand {
  double left_rad_s = 0.0;   ///< [rad/s]
  double right_rad_s = 0.0;  ///< [rad/s]
  /// True when both wheels are exactly zero.
  [[nodiscard]] bool is_zero() const noexcept { return left_rad_s == 0.0 && right_rad_s == 0.0; }
  friend bool operator==(const WheelCommand&, const WheelCommand&) = default;
};

/// The robot's drive geometry (defaults: hal::RobotDescription's).
using DriveGeometry = common::diff_drive::Geometry;

/// How far the operator may push the robot.
struct TeleopLimits {
  double max_linear_m_s = 0.5;     ///< [m/s] full stick forward
  double max_angular_rad_s = 1.5;  ///< [rad/s] full stick sideways
  double max_wheel_rad_s = 8.0;    ///< [rad/s] no wheel command beyond this
};

/// Axis shaping, applied to each axis alike.
struct AxisShaping {
  double deadzone = 0.08;  ///< [0, 1) stick travel read as zero
  double expo = 0.0;       ///< [0, 1] 0 = linear response, 1 = cubic
};

/// Everything the mapping needs.
struct TeleopConfig {
  DriveGeometry geometry;
  TeleopLimits limits;
  AxisShaping shaping;
};

/// Checks ranges (positive geometry and limits, deadzone in [0, 1), expo in
/// [0, 1]); the error names the offending field and value.
[[nodiscard]] common::Result<void> validate(const TeleopConfig& config);

/// The stick-to-wheels mapping above. Build it from a validated config.
class TeleopMapping {
 public:
  /// `config` should have passed validate(); out-of-range values are clamped.
  explicit TeleopMapping(const TeleopConfig& config) noexcept;

  /// Stick to wheel setpoints; zero unless `stick.deadman`.
  [[nodiscard]] WheelCommand map(const StickState& stick) const noexcept;
  /// Stick to body velocity (deadzone, expo, scaling; ignores the deadman).
  [[nodiscard]] Twist to_twist(const StickState& stick) const noexcept;
  /// Body velocity to wheel setpoints, with the wheel limit applied.
  [[nodiscard]] WheelCommand to_wheels(const Twist& twist) const noexcept;
  /// One axis through the deadzone and expo: [-1, 1] -> [-1, 1].
  [[nodiscard]] double shape(double axis) const noexcept;
  /// True when both axes are inside the deadzone (the stick is neutral).
  [[nodiscard]] bool is_neutral(const StickState& stick) const noexcept;
  /// The config in use.
  [[nodiscard]] const TeleopConfig& config() const noexcept { return config_; }

 private:
  TeleopConfig config_;
};

/// Differential-drive kinematics without any limit: the wheel speeds that
/// give `twist` exactly.
[[nodiscard]] WheelCommand twist_to_wheels(const Twist& twist, const DriveGeometry& geometry) noexcept;
/// The inverse: the body velocity given by wheel speeds.
[[nodiscard]] Twist wheels_to_twist(const WheelCommand& wheels, const DriveGeometry& geometry) noexcept;

}  // namespace rcss
