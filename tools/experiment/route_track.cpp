#include "tools/experiment/route_track.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace experiment {

double wrap_pi(double rad) noexcept {
  double a = std::remainder(rad, 2.0 * std::numbers::pi);
  if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
  return a;
}

RouteTrack::RouteTrack(std::vector<sim::Vec2> waypoints, int laps) : laps_(std::max(laps, 1)) {
  // A degenerate route (the world loader rejects it) becomes a zero-length
  // track rather than undefined behaviour.
  if (waypoints.empty()) waypoints.push_back({});
  if (waypoints.size() == 1) waypoints.push_back(waypoints.front());
  closed_ = sim::norm(waypoints.front() - waypoints.back()) < 0.05;
  if (!closed_) laps_ = 1;

  const int passes = closed_ ? laps_ + 1 : 1;
  points_.push_back(waypoints.front());
  for (int pass = 0; pass < passes; ++pass) {
    for (std::size_t i = 1; i < waypoints.size(); ++i) points_.push_back(waypoints[i]);
  }
  cumulative_m_.resize(points_.size(), 0.0);
  for (std::size_t i = 1; i < points_.size(); ++i) {
    cumulative_m_[i] = cumulative_m_[i - 1] + sim::norm(points_[i] - points_[i - 1]);
  }
  lap_length_m_ = cumulative_m_[waypoints.size() - 1];
}

RouteTrack RouteTrack::from_world(const sim::World& world) { return RouteTrack(world.route, world.laps); }

std::size_t RouteTrack::segment_at(double s_m) const noexcept {
  // Index i of the segment [i, i+1] holding s.
  const auto it = std::upper_bound(cumulative_m_.begin(), cumulative_m_.end(), s_m);
  std::size_t i = it == cumulative_m_.begin() ? 0 : static_cast<std::size_t>(it - cumulative_m_.begin()) - 1;
  return std::min(i, points_.size() - 2);
}

sim::Vec2 RouteTrack::point_at(double s_m) const noexcept {
  s_m = std::clamp(s_m, 0.0, length_m());
  const std::size_t i = segment_at(s_m);
  const double len = cumulative_m_[i + 1] - cumulative_m_[i];
  const double u = len > 0.0 ? (s_m - cumulative_m_[i]) / len : 0.0;
  return points_[i] + u * (points_[i + 1] - points_[i]);
}

double RouteTrack::heading_at(double s_m) const noexcept {
  std::size_t i = segment_at(std::clamp(s_m, 0.0, length_m()));
  // Skip zero-length segments (repeated points) forward, then backward.
  while (i + 2 < points_.size() && sim::norm(points_[i + 1] - points_[i]) <= 0.0) ++i;
  while (i > 0 && sim::norm(points_[i + 1] - points_[i]) <= 0.0) --i;
  const sim::Vec2 d = points_[i + 1] - points_[i];
  return std::atan2(d.y, d.x);
}

Projection RouteTrack::project(sim::Vec2 p, double s_min_m, double s_max_m) const noexcept {
  s_min_m = std::clamp(s_min_m, 0.0, length_m());
  s_max_m = std::clamp(s_max_m, s_min_m, length_m());
  Projection best{s_min_m, std::numeric_limits<double>::infinity()};
  for (std::size_t i = segment_at(s_min_m); i + 1 < points_.size() && cumulative_m_[i] <= s_max_m; ++i) {
    const sim::Vec2 a = points_[i];
    const sim::Vec2 d = points_[i + 1] - a;
    const double len = cumulative_m_[i + 1] - cumulative_m_[i];
    double u = len > 0.0 ? sim::dot(p - a, d) / (len * len) : 0.0;
    // Restrict to the part of the segment inside [s_min, s_max].
    const double u_lo = len > 0.0 ? std::max(0.0, (s_min_m - cumulative_m_[i]) / len) : 0.0;
    const double u_hi = len > 0.0 ? std::min(1.0, (s_max_m - cumulative_m_[i]) / len) : 0.0;
    u = std::clamp(u, u_lo, std::max(u_lo, u_hi));
    const sim::Vec2 q = a + u * d;
    const double dist = sim::norm(p - q);
    if (dist < best.distance_m) best = {cumulative_m_[i] + u * len, dist};
  }
  return best;
}

double RouteTrack::start_s(const sim::Pose& start) const noexcept {
  const sim::Vec2 p{start.x_m, start.y_m};
  const double first_pass = closed_ ? lap_length_m_ : length_m();
  const Projection nearest = project(p, 0.0, first_pass);
  // Among candidates close to the nearest, pick the best-aligned direction:
  // sample the first pass every 5 cm.
  double best_s = nearest.s_m;
  double best_align = std::abs(wrap_pi(heading_at(nearest.s_m) - start.heading_rad));
  for (double s = 0.0; s <= first_pass; s += 0.05) {
    const double dist = sim::norm(point_at(s) - p);
    if (dist > nearest.distance_m + 0.3) continue;
    const double align = std::abs(wrap_pi(heading_at(s) - start.heading_rad));
    if (align + 1e-9 < best_align - 0.2) {  // clearly better aligned
      best_align = align;
      best_s = project(p, std::max(0.0, s - 0.3), std::min(first_pass, s + 0.3)).s_m;
    }
  }
  // A loop's start at its very end is the same place as its beginning.
  if (closed_ && best_s >= lap_length_m_ - 1e-9) best_s = 0.0;
  return best_s;
}

double RouteTrack::finish_s(double start_s_m) const noexcept {
  if (closed_) return std::min(start_s_m + laps_ * lap_length_m_, length_m());
  return length_m();
}

}  // namespace experiment
