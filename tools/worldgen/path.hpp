#pragma once
// Smooth paths made of straight pieces and circular arcs, the geometry every
// family is built from: a corridor's centre line (its walls are the path
// offset to either side), a route round obstacles (arcs round each obstacle
// joined by common tangents). Pure: no I/O.

#include <optional>
#include <string>
#include <vector>

#include "sim/geometry.hpp"

namespace worldgen {

/// [m] distance from `p` to the polyline through `points` (infinity for
/// fewer than two points): how far a position is off a route.
[[nodiscard]] double polyline_distance(const std::vector<sim::Vec2>& points, sim::Vec2 p) noexcept;

/// One piece of a path: a straight (radius_m == 0) or an arc.
struct Piece {
  sim::Vec2 start;           ///< [m] where the piece begins
  double heading_rad = 0.0;  ///< [rad] direction of travel at its start
  double length_m = 0.0;     ///< [m] along the piece
  double radius_m = 0.0;     ///< [m] 0 for a straight
  double sweep_rad = 0.0;    ///< [rad] heading change over an arc, CCW positive
  sim::Vec2 centre;          ///< [m] centre of an arc
};

/// A continuous path (position and heading), built like a turtle.
class Path {
 public:
  /// Starts at `start` heading `heading_rad`.
  Path(sim::Vec2 start, double heading_rad);

  /// Goes straight on for `length_m` (>= 0; 0 adds nothing).
  void straight(double length_m);
  /// Turns on an arc of `radius_m` (> 0) by `sweep_rad` (CCW positive; 0 adds nothing).
  void arc(double radius_m, double sweep_rad);

  /// [m] total length.
  [[nodiscard]] double length() const noexcept { return length_m_; }
  /// Position at the end.
  [[nodiscard]] sim::Vec2 end() const noexcept { return end_; }
  /// [rad] heading at the end.
  [[nodiscard]] double end_heading() const noexcept { return heading_rad_; }
  /// The pieces in order.
  [[nodiscard]] const std::vector<Piece>& pieces() const noexcept { return pieces_; }

  /// Position and heading at arc length `s_m` (clamped to the path).
  [[nodiscard]] sim::Vec2 point_at(double s_m) const noexcept;
  /// See point_at().
  [[nodiscard]] double heading_at(double s_m) const noexcept;

  /// The path from `s0_m` to `s1_m` as waypoints: piece ends, straights
  /// split into steps of at most `max_step_m`, arcs into chords turning by
  /// at most `max_arc_step_rad` each.
  [[nodiscard]] std::vector<sim::Vec2> sample(double s0_m, double s1_m, double max_step_m,
                                              double max_arc_step_rad) const;

  /// The path offset sideways by `offset_m` (left positive) as a polyline:
  /// what a wall at that distance from the centre line is. On the outside
  /// of an arc the polygon is circumscribed (its chords never come nearer
  /// than the offset); on the inside it is inscribed, and an arc whose
  /// radius is not larger than the offset collapses to its centre point.
  /// Collinear and repeated points are merged.
  [[nodiscard]] std::vector<sim::Vec2> offset(double offset_m, double max_arc_step_rad) const;

 private:
  std::vector<Piece> pieces_;
  sim::Vec2 end_;
  double heading_rad_ = 0.0;
  double length_m_ = 0.0;
};

/// A circle a route goes round: centre, radius and direction of travel.
struct Guide {
  sim::Vec2 centre;         ///< [m]
  double radius_m = 0.0;    ///< [m] > 0
  int direction = 1;        ///< +1 counter-clockwise, -1 clockwise
};

/// A route that leaves the line y = `line_y_m` at x = `start_x_m` heading +x,
/// goes round `guides` in order (each arc joined to the next by their common
/// tangent), and comes back to the line, then runs along it to x = `end_x_m`.
/// The first and last guides must touch the line (centre at line_y +- radius,
/// on the side their direction turns to). Fails with a reason when a tangent
/// does not exist, an arc would sweep more than `max_sweep_rad`, or the path
/// runs backwards.
struct ChainResult {
  std::optional<Path> path;  ///< the route, when it exists
  std::string reason;        ///< why not, otherwise
};
[[nodiscard]] ChainResult chain_path(double start_x_m, double line_y_m, const std::vector<Guide>& guides,
                                     double end_x_m, double max_sweep_rad);

}  // namespace worldgen
