#pragma once
// Plane geometry for the simulator: points, wall segments, circular
// obstacles, and the one query the sonar model needs, the nearest obstacle
// point inside a beam cone. Pure functions, no allocation, no exceptions.

#include <cmath>
#include <limits>

namespace sim {

/// A point or vector in the world plane [m].
struct Vec2 {
  double x = 0.0;  ///< [m]
  double y = 0.0;  ///< [m]
};

/// Vector sum.
constexpr Vec2 operator+(Vec2 a, Vec2 b) noexcept { return {a.x + b.x, a.y + b.y}; }
/// Vector difference.
constexpr Vec2 operator-(Vec2 a, Vec2 b) noexcept { return {a.x - b.x, a.y - b.y}; }
/// Scaling.
constexpr Vec2 operator*(double k, Vec2 a) noexcept { return {k * a.x, k * a.y}; }
/// Dot product.
constexpr double dot(Vec2 a, Vec2 b) noexcept { return a.x * b.x + a.y * b.y; }
/// z component of the 3D cross product (positive when b is CCW from a).
constexpr double cross(Vec2 a, Vec2 b) noexcept { return a.x * b.y - a.y * b.x; }
/// Euclidean length. (std::hypot's overflow guard is not needed at world
/// scale and costs several times as much in the physics inner loop.)
inline double norm(Vec2 a) noexcept { return std::sqrt(a.x * a.x + a.y * a.y); }
/// Unit vector at angle `rad` from +x, CCW positive.
inline Vec2 unit(double rad) noexcept { return {std::cos(rad), std::sin(rad)}; }

/// A wall: a line segment from a to b (zero thickness).
struct Segment {
  Vec2 a;  ///< [m] one end
  Vec2 b;  ///< [m] the other end
};

/// A circular obstacle (a solid disc).
struct Circle {
  Vec2 centre;            ///< [m]
  double radius_m = 0.0;  ///< [m] > 0
};

/// A sonar beam: the sector with apex `apex`, axis `axis` (unit vector) and
/// half opening angle `half_angle_rad` in (0, pi/2). Unbounded in range; the
/// sensor model clips the distance afterwards.
struct Cone {
  Vec2 apex;               ///< [m] the sensor position
  Vec2 axis;               ///< unit vector along the beam axis
  double half_angle_rad;   ///< (0, pi/2)
  /// Builds a cone from an apex, an axis angle [rad] and a half angle [rad].
  static Cone make(Vec2 apex, double axis_rad, double half_angle_rad) noexcept {
    return Cone{apex, unit(axis_rad), half_angle_rad};
  }
};

/// "No echo": the distance returned when nothing lies in a cone or on a ray.
inline constexpr double kNoHit = std::numeric_limits<double>::infinity();

/// The point of segment s nearest to p.
Vec2 closest_point(Vec2 p, const Segment& s) noexcept;
/// Distance from p to segment s [m].
double distance(Vec2 p, const Segment& s) noexcept;
/// Distance from p to the disc c [m]; negative inside (minus the depth).
double distance(Vec2 p, const Circle& c) noexcept;

/// Distance t >= 0 along the ray p + t*u (u a unit vector) to the first
/// point of s, or kNoHit. A segment lying on the ray gives its nearest end
/// (or 0 when it covers p).
double ray_distance(Vec2 p, Vec2 u, const Segment& s) noexcept;
/// Distance t >= 0 along the ray p + t*u to the disc c (0 if p is inside), or kNoHit.
double ray_distance(Vec2 p, Vec2 u, const Circle& c) noexcept;

/// True when q lies in the closed cone (the apex itself included).
bool in_cone(const Cone& cone, Vec2 q) noexcept;

/// Distance from the cone's apex to the nearest point of s inside the cone,
/// or kNoHit. Exact: if the point of s nearest the apex is inside the cone it
/// is the answer; otherwise the constrained minimum of a convex distance over
/// the convex set s-within-cone lies on the cone's boundary, i.e. on one of
/// its two edge rays.
double cone_distance(const Cone& cone, const Segment& s) noexcept;
/// Same for a disc: nearest point of the disc inside the cone, or kNoHit.
double cone_distance(const Cone& cone, const Circle& c) noexcept;

/// Wraps an angle to (-180, 180] degrees.
double wrap_deg(double deg) noexcept;
/// Wraps an angle to (-pi, pi] radians.
double wrap_rad(double rad) noexcept;

/// pi.
inline constexpr double kPi = 3.14159265358979323846;
/// Degrees to radians.
constexpr double deg_to_rad(double deg) noexcept { return deg * kPi / 180.0; }
/// Radians to degrees.
constexpr double rad_to_deg(double rad) noexcept { return rad * 180.0 / kPi; }

}  // namespace sim
