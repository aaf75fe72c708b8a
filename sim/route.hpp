#pragma once
// Following a world's route and judging a run, for the demo, the experiment
// runner and the simulated operator. Pure: no clocks, no I/O; allocation only
// at construction.

#include <array>
#include <cstddef>
#include <vector>

#include "common/diff_drive.hpp"
#include "sim/world.hpp"

namespace sim {

/// A body-frame velocity command (linear_m_s forward, angular_rad_s CCW positive).
using Twist = common::diff_drive::BodyTwist;

/// Wheel angular velocities [rad/s] (left, right) for a twist on a
/// differential drive with the given wheel radius and wheel base [m].
[[nodiscard]] std::array<double, 2> wheel_speeds(const Twist& t, double wheel_radius_m, double wheel_base_m) noexcept;

/// Options of the pure-pursuit follower.
struct FollowerOptions {
  double lookahead_m = 0.6;          ///< [m] carrot distance along the route
  double speed_m_s = 0.35;           ///< [m/s] cruise speed
  double max_turn_rate_rad_s = 1.2;  ///< [rad/s] |angular| limit
  double slowdown_m = 0.6;           ///< [m] slows down linearly within this distance of the route's end
};

/// Pure pursuit along the world's route, repeated `laps` times, ending in
/// the goal circle. Progress along the route only moves forward (a window of
/// a few segments), so a route crossing itself (figure-8) is followed
/// through the crossing rather than short-cut.
class RouteFollower {
 public:
  explicit RouteFollower(const World& world, FollowerOptions options = {});
  /// Restarts from the route segment nearest to `start`.
  void reset(const Pose& start) noexcept;
  /// The command for the robot at `pose`; zero once finished().
  [[nodiscard]] Twist update(const Pose& pose) noexcept;
  /// True once the last segment is done and the robot is in the goal.
  [[nodiscard]] bool finished() const noexcept { return finished_; }
  /// Index of the route segment being followed (into the repeated route).
  [[nodiscard]] std::size_t segment() const noexcept { return segment_; }

 private:
  std::vector<Vec2> path_;  // the route repeated `laps` times, then the goal centre
  Goal goal_;
  FollowerOptions options_;
  std::size_t lap_segments_ = 1;  // segments of one lap: reset() searches only those
  std::size_t segment_ = 0;
  bool finished_ = false;
};

/// Whether a run is complete: the robot centre has come within
/// `waypoint_radius_m` of each route waypoint in order, starting at the
/// waypoint nearest the start, to the end of the route, `laps` times (laps
/// after the first cover the whole route, wrapping around), and is then
/// inside the goal circle.
class RunProgress {
 public:
  explicit RunProgress(const World& world, double waypoint_radius_m = 0.5);
  /// Restarts the count for a run starting at `start`.
  void reset(const Pose& start) noexcept;
  /// Feeds the robot's position; returns complete().
  bool update(Vec2 position) noexcept;
  /// True once every required waypoint was passed and the robot was in the goal.
  [[nodiscard]] bool complete() const noexcept { return complete_; }
  /// Waypoints passed so far in this run.
  [[nodiscard]] std::size_t passed() const noexcept { return passed_; }
  /// Waypoints the run has to pass.
  [[nodiscard]] std::size_t required() const noexcept { return required_; }
  /// Index of the next waypoint to pass.
  [[nodiscard]] std::size_t next_waypoint() const noexcept { return next_; }

 private:
  std::vector<Vec2> route_;
  Goal goal_;
  int laps_ = 1;
  double radius_m_;
  std::size_t next_ = 0;
  std::size_t passed_ = 0;
  std::size_t required_ = 0;
  bool complete_ = false;
};

}  // namespace sim
