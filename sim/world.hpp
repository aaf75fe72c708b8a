#pragma once
// A 2D world: wall segments, circular obstacles, the poses demonstrations
// start from, the route an operator follows and the goal that ends a run.
// The file format is specified in etc/worlds/README.md.

#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"
#include "sim/geometry.hpp"

namespace sim {

/// A robot pose in the world.
struct Pose {
  double x_m = 0.0;          ///< [m]
  double y_m = 0.0;          ///< [m]
  double heading_rad = 0.0;  ///< [rad] 0 along +x, counter-clockwise positive
};

/// Where a run ends: the robot centre inside this circle (after the laps).
struct Goal {
  Vec2 centre;            ///< [m]
  double radius_m = 0.0;  ///< [m] > 0
};

/// A floor patch with its own tyre friction: the axis-aligned rectangle
/// [x1, x2] x [y1, y2]. A wheel whose contact point lies inside uses its
/// coefficient; the last patch listed wins where patches overlap.
struct FloorPatch {
  Vec2 min;                        ///< [m] lower-left corner
  Vec2 max;                        ///< [m] upper-right corner
  double friction_coefficient = 0; ///< [1] > 0, tyre on this floor
};

/// A magnetic disturbance (steel furniture, a motor, rebar): near it the
/// compass reads `offset_deg` more than the true heading, fading with the
/// distance d from the centre as offset / (1 + (d / radius)^3) (the cube of
/// a dipole's field; half the offset at d = radius).
struct MagneticZone {
  Vec2 centre;             ///< [m]
  double offset_deg = 0;   ///< [deg] the compass error at the centre, CCW positive
  double radius_m = 0;     ///< [m] > 0, where the error has fallen to half
};

/// The contents of a world file, validated.
struct World {
  std::string name;               ///< "name"
  std::vector<Segment> walls;     ///< "walls"
  std::vector<Circle> circles;    ///< "circles"
  std::vector<Pose> starts;       ///< "starts" (heading converted to radians); never empty
  std::vector<Vec2> route;        ///< "route", ordered waypoints; at least 2
  Goal goal;                      ///< "goal"
  int laps = 1;                   ///< "laps" >= 1
  double friction_coefficient = 0;   ///< "friction": tyre friction on the floor; 0 = not given (the simulator's setting applies)
  std::vector<FloorPatch> floors;    ///< "floors": patches with their own friction
  std::vector<MagneticZone> magnetic_zones;  ///< "magnetic_zones"

  /// [1] the tyre friction at p: the last floor patch containing p, else
  /// the world's friction, else `fallback` (0 = no traction limit).
  [[nodiscard]] double friction_at(Vec2 p, double fallback) const noexcept;
  /// [deg] the compass error at p: the sum of every zone's faded offset.
  [[nodiscard]] double magnetic_offset_deg(Vec2 p) const noexcept;

  /// Distance from p to the nearest obstacle surface [m] (negative inside a
  /// circle); +infinity in an empty world.
  [[nodiscard]] double clearance(Vec2 p) const noexcept;
  /// True when a disc of `radius_m` at `centre` overlaps any wall or circle.
  [[nodiscard]] bool overlaps(Vec2 centre, double radius_m) const noexcept;
  /// True when `p` is inside the goal circle.
  [[nodiscard]] bool in_goal(Vec2 p) const noexcept;
};

/// Checks applied while loading, beyond the format itself.
struct WorldCheck {
  /// [m] every start and route waypoint must leave room for a body of this
  /// radius (no overlap with any wall or circle); 0 checks points only.
  double body_radius_m = 0.25;
};

/// Parses world JSON. `source` names the file in error messages, which read
/// "<source>: <field>: <what is wrong>" (code "bad_world").
common::Result<World> parse_world(std::string_view json_text, std::string_view source,
                                  const WorldCheck& check = {});
/// Reads and parses a world file (code "io" when it cannot be read).
common::Result<World> load_world(const std::string& path, const WorldCheck& check = {});

}  // namespace sim
