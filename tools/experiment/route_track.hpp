#pragma once
// A world's route as a polyline measured by arc length, shared by the
// virtual operator (where to steer) and the trial judge (how far a run got).
// A closed route (first waypoint == last) is repeated so that a run starting
// anywhere on it can cover `laps` whole laps; an open route is used once.
// Pure: no clocks, no I/O; allocation only at construction.

#include <cstddef>
#include <vector>

#include "sim/geometry.hpp"
#include "sim/world.hpp"

namespace experiment {

/// The nearest route point to a position, searched within an arc-length range.
struct Projection {
  double s_m = 0.0;         ///< [m] arc length of the nearest point
  double distance_m = 0.0;  ///< [m] from the position to it
};

class RouteTrack {
 public:
  /// `waypoints` needs at least 2 points; a closed route (ends within
  /// 5 cm of each other) is repeated laps + 1 times.
  RouteTrack(std::vector<sim::Vec2> waypoints, int laps);
  /// The route of a world file, with its laps.
  static RouteTrack from_world(const sim::World& world);

  /// True when the route is a loop.
  [[nodiscard]] bool closed() const noexcept { return closed_; }
  /// Laps a run must cover (1 for an open route).
  [[nodiscard]] int laps() const noexcept { return laps_; }
  /// [m] length of one pass over the waypoints.
  [[nodiscard]] double lap_length_m() const noexcept { return lap_length_m_; }
  /// [m] length of the whole (repeated) polyline.
  [[nodiscard]] double length_m() const noexcept { return cumulative_m_.back(); }

  /// The point at arc length s (clamped to the polyline).
  [[nodiscard]] sim::Vec2 point_at(double s_m) const noexcept;
  /// Direction of travel at arc length s [rad].
  [[nodiscard]] double heading_at(double s_m) const noexcept;
  /// Nearest point to p among arc lengths in [s_min, s_max] (clamped).
  [[nodiscard]] Projection project(sim::Vec2 p, double s_min_m, double s_max_m) const noexcept;
  /// Where a run starting at `start` begins: the nearest point of the first
  /// pass (the whole route when open), preferring, among points within
  /// 0.3 m of the nearest, the one whose direction best matches the heading
  /// (a figure-8's crossing is on the route twice).
  [[nodiscard]] double start_s(const sim::Pose& start) const noexcept;
  /// [m] the arc length a run starting at s must reach to be complete:
  /// s + laps * lap length for a loop, the route's end otherwise.
  [[nodiscard]] double finish_s(double start_s_m) const noexcept;

  /// The polyline's points (the route repeated as described above).
  [[nodiscard]] const std::vector<sim::Vec2>& points() const noexcept { return points_; }

 private:
  std::size_t segment_at(double s_m) const noexcept;

  std::vector<sim::Vec2> points_;
  std::vector<double> cumulative_m_;  // arc length at each point
  double lap_length_m_ = 0.0;
  int laps_ = 1;
  bool closed_ = false;
};

/// Wraps an angle to (-pi, pi].
[[nodiscard]] double wrap_pi(double rad) noexcept;

}  // namespace experiment
