#include "sim/geometry.hpp"

#include <algorithm>

namespace sim {

namespace {
// Relative tolerance for "parallel" and "on the boundary" decisions; the
// world is metres across, so 1e-12 is far below any physical meaning.
constexpr double kEps = 1e-12;
}  // namespace

Vec2 closest_point(Vec2 p, const Segment& s) noexcept {
  const Vec2 ab = s.b - s.a;
  const double len2 = dot(ab, ab);
  if (len2 <= 0.0) return s.a;
  const double t = std::clamp(dot(p - s.a, ab) / len2, 0.0, 1.0);
  return s.a + t * ab;
}

double distance(Vec2 p, const Segment& s) noexcept { return norm(p - closest_point(p, s)); }

double distance(Vec2 p, const Circle& c) noexcept { return norm(p - c.centre) - c.radius_m; }

double ray_distance(Vec2 p, Vec2 u, const Segment& s) noexcept {
  const Vec2 ab = s.b - s.a;
  const Vec2 ap = s.a - p;
  const double denom = cross(u, ab);
  const double scale = std::max(1.0, dot(ab, ab));
  if (std::abs(denom) <= kEps * scale) {
    // Parallel. Only a segment on the ray's line can be hit.
    if (std::abs(cross(ap, u)) > kEps * scale) return kNoHit;
    const double ta = dot(s.a - p, u);
    const double tb = dot(s.b - p, u);
    const double hi = std::max(ta, tb);
    if (hi < 0.0) return kNoHit;
    return std::max(0.0, std::min(ta, tb));
  }
  const double t = cross(ap, ab) / denom;  // along the ray
  const double w = cross(ap, u) / denom;   // along the segment, 0..1
  if (t < 0.0 || w < -kEps || w > 1.0 + kEps) return kNoHit;
  return t;
}

double ray_distance(Vec2 p, Vec2 u, const Circle& c) noexcept {
  const Vec2 w = c.centre - p;
  const double tc = dot(w, u);
  const double d2 = dot(w, w) - tc * tc;  // squared distance from the centre to the ray's line
  const double r2 = c.radius_m * c.radius_m;
  if (d2 > r2) return kNoHit;
  const double half_chord = std::sqrt(r2 - d2);
  const double t0 = tc - half_chord;
  if (t0 >= 0.0) return t0;
  if (tc + half_chord >= 0.0) return 0.0;  // p inside the disc
  return kNoHit;
}

bool in_cone(const Cone& cone, Vec2 q) noexcept {
  const Vec2 v = q - cone.apex;
  const double len = norm(v);
  if (len <= 0.0) return true;
  // Angle between v and the axis at most the half angle, with a hair of
  // tolerance so a point exactly on an edge ray counts as inside.
  return dot(v, cone.axis) >= len * std::cos(cone.half_angle_rad) - kEps * std::max(1.0, len);
}

namespace {
// The two edge rays of a cone: the axis turned by -half and +half.
void edge_rays(const Cone& cone, Vec2& right, Vec2& left) noexcept {
  const double c = std::cos(cone.half_angle_rad);
  const double s = std::sin(cone.half_angle_rad);
  const Vec2 a = cone.axis;
  right = {a.x * c + a.y * s, -a.x * s + a.y * c};
  left = {a.x * c - a.y * s, a.x * s + a.y * c};
}
}  // namespace

double cone_distance(const Cone& cone, const Segment& s) noexcept {
  const Vec2 q = closest_point(cone.apex, s);
  if (in_cone(cone, q)) return norm(q - cone.apex);
  Vec2 right, left;
  edge_rays(cone, right, left);
  return std::min(ray_distance(cone.apex, right, s), ray_distance(cone.apex, left, s));
}

double cone_distance(const Cone& cone, const Circle& c) noexcept {
  const Vec2 w = c.centre - cone.apex;
  const double dc = norm(w);
  if (dc <= c.radius_m) return 0.0;
  // The disc's nearest point lies on the line to its centre, so it is in the
  // cone exactly when the centre's direction is.
  if (in_cone(cone, c.centre)) return dc - c.radius_m;
  Vec2 right, left;
  edge_rays(cone, right, left);
  return std::min(ray_distance(cone.apex, right, c), ray_distance(cone.apex, left, c));
}

double wrap_deg(double deg) noexcept {
  double r = std::fmod(deg, 360.0);
  if (r <= -180.0) r += 360.0;
  if (r > 180.0) r -= 360.0;
  return r;
}

double wrap_rad(double rad) noexcept {
  double r = std::fmod(rad, 2.0 * kPi);
  if (r <= -kPi) r += 2.0 * kPi;
  if (r > kPi) r -= 2.0 * kPi;
  return r;
}

}  // namespace sim
