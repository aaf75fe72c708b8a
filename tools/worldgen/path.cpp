#include "tools/worldgen/path.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace worldgen {

using sim::Vec2;

double polyline_distance(const std::vector<Vec2>& points, Vec2 p) noexcept {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < points.size(); ++i) best = std::min(best, sim::distance(p, sim::Segment{points[i], points[i + 1]}));
  return best;
}

namespace {

constexpr double kTwoPi = 2.0 * sim::kPi;

Vec2 left_normal(double heading_rad) { return {-std::sin(heading_rad), std::cos(heading_rad)}; }

// Point and heading `s` metres into piece `p` (0 <= s <= length).
Vec2 piece_point(const Piece& p, double s) {
  if (p.radius_m == 0.0) return p.start + s * sim::unit(p.heading_rad);
  const double turn = std::copysign(s / p.radius_m, p.sweep_rad);
  const double a0 = std::atan2(p.start.y - p.centre.y, p.start.x - p.centre.x);
  return p.centre + p.radius_m * sim::unit(a0 + turn);
}

double piece_heading(const Piece& p, double s) {
  if (p.radius_m == 0.0) return p.heading_rad;
  return p.heading_rad + std::copysign(s / p.radius_m, p.sweep_rad);
}

// Drops repeated points and points in the middle of a straight run.
std::vector<Vec2> merge(const std::vector<Vec2>& pts) {
  std::vector<Vec2> out;
  for (const Vec2& p : pts) {
    if (!out.empty() && sim::norm(p - out.back()) < 1e-9) continue;
    if (out.size() >= 2) {
      const Vec2 a = out[out.size() - 2];
      const Vec2 b = out.back();
      const Vec2 u = b - a;
      const Vec2 v = p - b;
      if (std::abs(sim::cross(u, v)) <= 1e-12 * std::max(1.0, sim::norm(u) * sim::norm(v)) && sim::dot(u, v) > 0.0) {
        out.back() = p;
        continue;
      }
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace

Path::Path(Vec2 start, double heading_rad) : end_(start), heading_rad_(heading_rad) {}

void Path::straight(double length_m) {
  if (!(length_m > 0.0)) return;
  Piece p;
  p.start = end_;
  p.heading_rad = heading_rad_;
  p.length_m = length_m;
  pieces_.push_back(p);
  end_ = end_ + length_m * sim::unit(heading_rad_);
  length_m_ += length_m;
}

void Path::arc(double radius_m, double sweep_rad) {
  if (sweep_rad == 0.0 || !(radius_m > 0.0)) return;
  Piece p;
  p.start = end_;
  p.heading_rad = heading_rad_;
  p.radius_m = radius_m;
  p.sweep_rad = sweep_rad;
  p.length_m = radius_m * std::abs(sweep_rad);
  p.centre = end_ + std::copysign(radius_m, sweep_rad) * left_normal(heading_rad_);
  pieces_.push_back(p);
  end_ = piece_point(p, p.length_m);
  heading_rad_ += sweep_rad;
  length_m_ += p.length_m;
}

Vec2 Path::point_at(double s_m) const noexcept {
  if (pieces_.empty()) return end_;
  double s = std::clamp(s_m, 0.0, length_m_);
  for (const Piece& p : pieces_) {
    if (s <= p.length_m) return piece_point(p, s);
    s -= p.length_m;
  }
  return end_;
}

double Path::heading_at(double s_m) const noexcept {
  if (pieces_.empty()) return heading_rad_;
  double s = std::clamp(s_m, 0.0, length_m_);
  for (const Piece& p : pieces_) {
    if (s <= p.length_m) return piece_heading(p, s);
    s -= p.length_m;
  }
  return heading_rad_;
}

std::vector<Vec2> Path::sample(double s0_m, double s1_m, double max_step_m, double max_arc_step_rad) const {
  std::vector<Vec2> out;
  const double s0 = std::clamp(s0_m, 0.0, length_m_);
  const double s1 = std::clamp(s1_m, s0, length_m_);
  out.push_back(point_at(s0));
  double base = 0.0;  // arc length at the start of the piece
  for (const Piece& p : pieces_) {
    const double a = std::max(s0, base);
    const double b = std::min(s1, base + p.length_m);
    if (b > a + 1e-12) {
      const double max_step = p.radius_m == 0.0 ? max_step_m : max_arc_step_rad * p.radius_m;
      const int n = std::max(1, static_cast<int>(std::ceil((b - a) / max_step - 1e-9)));
      for (int k = 1; k <= n; ++k) out.push_back(piece_point(p, a - base + (b - a) * k / n));
    }
    base += p.length_m;
  }
  std::vector<Vec2> dedup;
  for (const Vec2& q : out)
    if (dedup.empty() || sim::norm(q - dedup.back()) > 1e-9) dedup.push_back(q);
  return dedup;
}

std::vector<Vec2> Path::offset(double offset_m, double max_arc_step_rad) const {
  std::vector<Vec2> pts;
  for (const Piece& p : pieces_) {
    if (p.radius_m == 0.0) {
      const Vec2 n = offset_m * left_normal(p.heading_rad);
      pts.push_back(p.start + n);
      pts.push_back(p.start + p.length_m * sim::unit(p.heading_rad) + n);
      continue;
    }
    // Left of a counter-clockwise arc is towards its centre.
    const double rho = p.sweep_rad > 0.0 ? p.radius_m - offset_m : p.radius_m + offset_m;
    const double a0 = std::atan2(p.start.y - p.centre.y, p.start.x - p.centre.x);
    const int n = std::max(1, static_cast<int>(std::ceil(std::abs(p.sweep_rad) / max_arc_step_rad - 1e-9)));
    const double step = p.sweep_rad / n;
    if (rho > p.radius_m) {
      // Outside: vertices where the tangents at a0 + k*step meet.
      const double r = rho / std::cos(step / 2.0);
      for (int k = 0; k < n; ++k) pts.push_back(p.centre + r * sim::unit(a0 + (k + 0.5) * step));
    } else if (rho > 0.02) {
      for (int k = 0; k <= n; ++k) pts.push_back(p.centre + rho * sim::unit(a0 + k * step));
    } else {
      pts.push_back(p.centre);
    }
  }
  return merge(pts);
}

ChainResult chain_path(double start_x_m, double line_y_m, const std::vector<Guide>& guides, double end_x_m,
                       double max_sweep_rad) {
  ChainResult result;
  if (guides.empty()) {
    result.reason = "no guide circles";
    return result;
  }
  const Guide& first = guides.front();
  const Guide& last = guides.back();
  if (std::abs(first.centre.y - (line_y_m + first.direction * first.radius_m)) > 1e-9 ||
      std::abs(last.centre.y - (line_y_m + last.direction * last.radius_m)) > 1e-9) {
    result.reason = "first and last guides must touch the centre line";
    return result;
  }
  // Entry and exit points on each guide, and the tangent lengths between.
  std::vector<Vec2> entry(guides.size());
  std::vector<Vec2> exit(guides.size());
  std::vector<double> tangent(guides.size(), 0.0);
  entry.front() = {first.centre.x, line_y_m};
  exit.back() = {last.centre.x, line_y_m};
  for (std::size_t k = 0; k + 1 < guides.size(); ++k) {
    const Guide& g1 = guides[k];
    const Guide& g2 = guides[k + 1];
    // The tangent's left normal n satisfies (c2 - c1).n = d2 r2 - d1 r1, and
    // each touching point is c - d r n.
    const Vec2 delta = g2.centre - g1.centre;
    const double dist = sim::norm(delta);
    const double k_off = g2.direction * g2.radius_m - g1.direction * g1.radius_m;
    if (dist < 1e-9 || std::abs(k_off) > dist + 1e-9) {
      result.reason = "guides " + std::to_string(k) + " and " + std::to_string(k + 1) + " have no common tangent";
      return result;
    }
    const double psi = std::atan2(delta.y, delta.x) + std::acos(std::clamp(k_off / dist, -1.0, 1.0));
    const Vec2 n{std::cos(psi), std::sin(psi)};
    exit[k] = g1.centre - (g1.direction * g1.radius_m) * n;
    entry[k + 1] = g2.centre - (g2.direction * g2.radius_m) * n;
    tangent[k] = sim::norm(entry[k + 1] - exit[k]);
  }
  if (first.centre.x < start_x_m - 1e-9 || last.centre.x > end_x_m + 1e-9) {
    result.reason = "the guides do not fit between the start and the end";
    return result;
  }
  Path path({start_x_m, line_y_m}, 0.0);
  path.straight(first.centre.x - start_x_m);
  for (std::size_t k = 0; k < guides.size(); ++k) {
    const Guide& g = guides[k];
    const double b_in = std::atan2(entry[k].y - g.centre.y, entry[k].x - g.centre.x);
    const double b_out = std::atan2(exit[k].y - g.centre.y, exit[k].x - g.centre.x);
    double sweep = std::fmod(g.direction * (b_out - b_in), kTwoPi);
    if (sweep < 0.0) sweep += kTwoPi;
    if (sweep > kTwoPi - 1e-9) sweep = 0.0;
    if (sweep > max_sweep_rad) {
      result.reason = "the route would loop round guide " + std::to_string(k);
      return result;
    }
    path.arc(g.radius_m, g.direction * sweep);
    if (k + 1 < guides.size()) path.straight(tangent[k]);
  }
  path.straight(end_x_m - last.centre.x);
  if (sim::norm(path.end() - Vec2{end_x_m, line_y_m}) > 1e-6 || std::abs(std::remainder(path.end_heading(), kTwoPi)) > 1e-6) {
    result.reason = "the route does not come back to the centre line";
    return result;
  }
  result.path = std::move(path);
  return result;
}

}  // namespace worldgen
