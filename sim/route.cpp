#include "sim/route.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include "common/diff_drive.hpp"

namespace sim {

std::array<double, 2> wheel_speeds(const Twist& t, double wheel_radius_m, double wheel_base_m) noexcept {
  return common::diff_drive::wheel_speeds(t, {wheel_radius_m, wheel_base_m});
}

RouteFollower::RouteFollower(const World& world, FollowerOptions options) : goal_(world.goal), options_(options) {
  for (int lap = 0; lap < world.laps; ++lap) {
    for (std::size_t i = 0; i < world.route.size(); ++i) {
      // Do not repeat a closing point that equals the next lap's first.
      if (lap > 0 && i == 0 && norm(world.route[0] - path_.back()) < 1e-9) continue;
      path_.push_back(world.route[i]);
    }
  }
  // A hand-built World may lack a route; then the path is the goal alone and
  // update() returns zero.
  if (path_.empty() || norm(path_.back() - goal_.centre) > 1e-9) path_.push_back(goal_.centre);
  lap_segments_ = world.route.empty() ? 0 : world.route.size() - 1;
}

void RouteFollower::reset(const Pose& start) noexcept {
  finished_ = false;
  segment_ = 0;
  // Nearest segment of the first lap only, so a closed route repeated for
  // several laps starts on its first lap.
  const Vec2 p{start.x_m, start.y_m};
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < lap_segments_ && k + 1 < path_.size(); ++k) {
    const double d = distance(p, Segment{path_[k], path_[k + 1]});
    if (d < best - 1e-9) {
      best = d;
      segment_ = k;
    }
  }
}

Twist RouteFollower::update(const Pose& pose) noexcept {
  if (finished_ || path_.size() < 2) return {};
  const Vec2 p{pose.x_m, pose.y_m};
  const std::size_t last = path_.size() - 2;  // index of the last segment

  // Forward-only progress: look at the next few segments only.
  std::size_t best_k = segment_;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t k = segment_; k <= std::min(last, segment_ + 3); ++k) {
    const double d = distance(p, Segment{path_[k], path_[k + 1]});
    if (d < best_d - 1e-9) {
      best_d = d;
      best_k = k;
    }
  }
  segment_ = best_k;

  // Walk `lookahead` along the path from the projection onto the segment.
  const Segment seg{path_[segment_], path_[segment_ + 1]};
  Vec2 from = closest_point(p, seg);
  double left = options_.lookahead_m;
  Vec2 target = path_.back();
  std::size_t k = segment_;
  while (true) {
    const Vec2 to = path_[k + 1];
    const double len = norm(to - from);
    if (len >= left) {
      target = from + (left / len) * (to - from);
      break;
    }
    left -= len;
    if (k == last) {
      target = to;
      break;
    }
    from = to;
    ++k;
  }

  // Remaining distance along the path, for the slowdown at the end.
  double remaining = norm(path_[segment_ + 1] - closest_point(p, seg));
  for (std::size_t j = segment_ + 1; j <= last && remaining < options_.slowdown_m; ++j) remaining += norm(path_[j + 1] - path_[j]);

  if (segment_ == last && norm(p - goal_.centre) <= goal_.radius_m) {
    finished_ = true;
    return {};
  }

  const Vec2 d = target - p;
  const double alpha = wrap_rad(std::atan2(d.y, d.x) - pose.heading_rad);
  const double dist = std::max(norm(d), 1e-6);
  double speed = options_.speed_m_s * std::clamp(remaining / options_.slowdown_m, 0.25, 1.0);
  // Turn on the spot-ish when the carrot is behind.
  if (std::abs(alpha) > kPi / 2.0) speed = 0.0;
  const double curvature = 2.0 * std::sin(alpha) / dist;
  double turn = speed > 0.0 ? speed * curvature : std::copysign(options_.max_turn_rate_rad_s / 2.0, alpha);
  turn = std::clamp(turn, -options_.max_turn_rate_rad_s, options_.max_turn_rate_rad_s);
  return Twist{speed, turn};
}

RunProgress::RunProgress(const World& world, double waypoint_radius_m)
    : route_(world.route), goal_(world.goal), laps_(world.laps), radius_m_(waypoint_radius_m) {}

void RunProgress::reset(const Pose& start) noexcept {
  const Vec2 p{start.x_m, start.y_m};
  std::size_t nearest = 0;
  for (std::size_t i = 1; i < route_.size(); ++i)
    if (norm(route_[i] - p) < norm(route_[nearest] - p)) nearest = i;
  next_ = nearest;
  passed_ = 0;
  required_ = (route_.size() - nearest) + static_cast<std::size_t>(laps_ - 1) * route_.size();
  complete_ = false;
}

bool RunProgress::update(Vec2 position) noexcept {
  if (complete_) return true;
  if (route_.empty()) {
    complete_ = norm(position - goal_.centre) <= goal_.radius_m;
    return complete_;
  }
  // Several waypoints may fall within reach at once on a dense route.
  while (passed_ < required_ && norm(position - route_[next_]) <= radius_m_) {
    ++passed_;
    next_ = (next_ + 1) % route_.size();
  }
  if (passed_ >= required_ && norm(position - goal_.centre) <= goal_.radius_m) complete_ = true;
  return complete_;
}

}  // namespace sim
