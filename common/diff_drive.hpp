#pragma once
// Differential-drive kinematics, written once (issue 12): wheel speeds <->
// body twist, and odometry (pose integration). Left wheel index 0, right 1;
// counter-clockwise turns are positive, as everywhere in the project.

#include <array>
#include <cmath>
#include <numbers>

namespace common::diff_drive {

/// The geometry the formulas need.
struct Geometry {
  double wheel_radius_m = 0.08;  ///< [m]
  double wheel_base_m = 0.40;    ///< [m] distance between the wheel contact points
};

/// Body velocity in the body frame.
struct BodyTwist {
  double linear_m_s = 0.0;     ///< [m/s] forward
  double angular_rad_s = 0.0;  ///< [rad/s] counter-clockwise
};

/// Planar pose in the world frame.
struct Pose {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;  ///< 0 along +x, counter-clockwise positive
};

/// Wheel angular speeds [rad/s] {left, right} that give `twist`.
[[nodiscard]] constexpr std::array<double, 2> wheel_speeds(const BodyTwist& twist, const Geometry& g) noexcept {
  const double half_base = g.wheel_base_m / 2.0;
  return {(twist.linear_m_s - twist.angular_rad_s * half_base) / g.wheel_radius_m,
          (twist.linear_m_s + twist.angular_rad_s * half_base) / g.wheel_radius_m};
}

/// The body twist the wheel angular speeds [rad/s] give.
[[nodiscard]] constexpr BodyTwist body_twist(double left_rad_s, double right_rad_s, const Geometry& g) noexcept {
  return {g.wheel_radius_m * (right_rad_s + left_rad_s) / 2.0,
          g.wheel_radius_m * (right_rad_s - left_rad_s) / g.wheel_base_m};
}

/// Moves `pose` by a constant `twist` held for `dt_s` seconds, exactly: the
/// body follows a circular arc (a straight line when it does not turn).
/// Exact rather than Euler/Runge-Kutta so that odometry does not drift with
/// the step size; below |dtheta| = 1e-9 rad the arc formula loses precision
/// (it divides by the angular speed), so the straight-line limit is used.
[[nodiscard]] inline Pose integrate(const Pose& pose, const BodyTwist& twist, double dt_s) noexcept {
  const double dtheta = twist.angular_rad_s * dt_s;
  Pose out = pose;
  if (std::abs(dtheta) < 1e-9) {
    // Straight-line limit, evaluated at the mid heading (second order in dtheta).
    const double mid = pose.heading_rad + dtheta / 2.0;
    out.x_m += twist.linear_m_s * dt_s * std::cos(mid);
    out.y_m += twist.linear_m_s * dt_s * std::sin(mid);
  } else {
    const double radius_m = twist.linear_m_s / twist.angular_rad_s;
    out.x_m += radius_m * (std::sin(pose.heading_rad + dtheta) - std::sin(pose.heading_rad));
    out.y_m -= radius_m * (std::cos(pose.heading_rad + dtheta) - std::cos(pose.heading_rad));
  }
  out.heading_rad = std::remainder(pose.heading_rad + dtheta, 2.0 * std::numbers::pi);
  return out;
}

/// Odometry from wheel angle increments [rad] over one step: the arc the
/// wheels describe (independent of how long the step took).
[[nodiscard]] inline Pose integrate_wheels(const Pose& pose, double left_delta_rad, double right_delta_rad,
                                           const Geometry& g) noexcept {
  return integrate(pose, body_twist(left_delta_rad, right_delta_rad, g), 1.0);
}

}  // namespace common::diff_drive
