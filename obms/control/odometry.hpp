#pragma once
// The robot's own pose estimate (issue 13): dead reckoning from the wheel
// encoders, with the compass fused for heading by a complementary filter.
// Telemetry's `truth` exists only in the simulator; this is what a real
// robot knows about where it is. Computed on the control thread from each
// tick's SensorFrame; no allocation, no I/O.
//
// Why a complementary filter for heading only: encoder odometry is smooth
// and precise over a short time, but a 0.5 % difference between the wheel
// radii turns into a heading error that grows without bound, and position
// error grows with the heading error times the distance. The compass is
// noisy (about 1 deg per reading) but does not drift. Low-passing the
// compass and high-passing the encoder heading gives the encoders' short-term
// precision with the compass's long-term accuracy. Position has no absolute
// sensor on this robot, so it stays dead reckoning.

#include <cstdint>

#include "common/diff_drive.hpp"
#include "hal/robot.hpp"

namespace obms {

/// [odometry] in obms.toml.
struct OdometryOptions {
  /// Pull the heading towards the compass (when the robot has one).
  bool fuse_compass = true;
  /// [s] the filter's time constant: the compass corrects the encoder heading
  /// with gain dt / (tau + dt) per tick. Longer = smoother, slower to correct
  /// a drift; 2 s at 20 Hz averages about 40 compass readings.
  double compass_time_constant_s = 2.0;
};

class Odometry {
 public:
  /// `description`: the nominal geometry and encoder resolution the increments
  /// are converted with; its has_compass gates the fusion.
  Odometry(const hal::RobotDescription& description, const OdometryOptions& options) noexcept;

  /// One tick: integrates the encoder increments since the previous frame
  /// (the first frame only sets the reference) and, with the compass fused,
  /// moves the heading towards the compass reading by the filter's gain.
  /// An increment no wheel could make in the time between the frames (a
  /// board reset, counts that jumped) is not integrated: it is counted in
  /// rejected_steps() and the reference moves on.
  void update(const hal::SensorFrame& frame) noexcept;

  /// Sets the pose. The next update() integrates from the encoders as they
  /// are then, so no motion before the reset is added afterwards.
  void reset(const common::diff_drive::Pose& pose) noexcept;

  [[nodiscard]] const common::diff_drive::Pose& pose() const noexcept { return pose_; }
  /// [m] path length the wheels' mid-point travelled since start (for drift
  /// as a fraction of the distance travelled).
  [[nodiscard]] double distance_m() const noexcept { return distance_m_; }
  /// Encoder increments refused as impossible.
  [[nodiscard]] std::uint64_t rejected_steps() const noexcept { return rejected_steps_; }
  /// True once a frame has been seen (before that the pose is the reset/start value).
  [[nodiscard]] bool started() const noexcept { return have_reference_; }

 private:
  common::diff_drive::Geometry geometry_;
  double rad_per_tick_;
  double max_wheel_speed_rad_s_;
  bool fuse_compass_;
  double time_constant_s_;
  common::diff_drive::Pose pose_{};
  bool have_reference_ = false;
  bool heading_set_ = false;  // reset() gave a heading: the compass must not snap it at the first frame
  std::array<std::int64_t, hal::kWheelCount> last_ticks_{};
  common::Duration last_t_{0};
  double distance_m_ = 0.0;
  std::uint64_t rejected_steps_ = 0;
};

/// The same pose in the HAL's type (Snapshot, store::Sample, telemetry).
[[nodiscard]] inline hal::Pose2D to_hal_pose(const common::diff_drive::Pose& p) noexcept {
  return {p.x_m, p.y_m, p.heading_rad};
}

}  // namespace obms
