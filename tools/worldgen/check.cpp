#include "tools/worldgen/check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "sim/simulation.hpp"
#include "tools/worldgen/path.hpp"

namespace worldgen {

using sim::Vec2;

namespace {

std::string fixed3(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

common::Error broken(const std::string& source, const std::string& what) { return common::fail("check", source + ": " + what); }

double orient(Vec2 a, Vec2 b, Vec2 c) { return sim::cross(b - a, c - a); }

// True when the segments cross at a point inside both (touching at an end,
// as a wall stub on a wall does, is allowed).
bool cross_properly(const sim::Segment& s, const sim::Segment& t) {
  const double eps = 1e-12;
  const double d1 = orient(s.a, s.b, t.a);
  const double d2 = orient(s.a, s.b, t.b);
  const double d3 = orient(t.a, t.b, s.a);
  const double d4 = orient(t.a, t.b, s.b);
  return ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps)) && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps));
}

// The tightest turn of a polyline: over every window of at least 0.5 m
// between segment midpoints, the length divided by the heading change.
// For waypoints on an arc this is the arc's radius (to within the chords'
// 0.2 %); the window keeps the file's mm rounding to about 2 %.
double tightest_turn(const std::vector<Vec2>& route) {
  std::vector<double> heading;
  std::vector<double> mid;  // arc length at each segment's midpoint
  double s = 0.0;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) {
    const Vec2 d = route[i + 1] - route[i];
    const double len = sim::norm(d);
    heading.push_back(std::atan2(d.y, d.x));
    mid.push_back(s + len / 2.0);
    s += len;
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < heading.size(); ++k) {
    double turn = 0.0;
    for (std::size_t j = k + 1; j < heading.size(); ++j) {
      turn += sim::wrap_rad(heading[j] - heading[j - 1]);
      const double span = mid[j] - mid[k];
      if (span < 0.5 || std::abs(turn) < 1e-9) continue;
      best = std::min(best, span / std::abs(turn));
    }
  }
  return best;
}

}  // namespace

common::Result<CheckReport> check_world_text(const std::string& text, const std::string& source, const CheckOptions& o) {
  auto parsed = sim::parse_world(text, source, sim::WorldCheck{o.body_radius_m});
  if (!parsed) return std::move(parsed).error();
  const sim::World& w = *parsed;
  CheckReport report;

  // Walls: no two cross.
  for (std::size_t i = 0; i < w.walls.size(); ++i)
    for (std::size_t j = i + 1; j < w.walls.size(); ++j)
      if (cross_properly(w.walls[i], w.walls[j]))
        return broken(source, "walls[" + std::to_string(i) + "] and walls[" + std::to_string(j) + "] cross");

  // The route: clearance everywhere (every centimetre) and no tight turns.
  const double need = o.body_radius_m + o.clearance_m;
  double worst = std::numeric_limits<double>::infinity();
  Vec2 worst_at;
  for (std::size_t i = 0; i + 1 < w.route.size(); ++i) {
    const Vec2 a = w.route[i];
    const Vec2 b = w.route[i + 1];
    const int n = std::max(1, static_cast<int>(std::ceil(sim::norm(b - a) / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Vec2 p = a + (static_cast<double>(k) / n) * (b - a);
      const double c = w.clearance(p);
      if (c < worst) {
        worst = c;
        worst_at = p;
      }
    }
  }
  report.route_clearance_m = worst - o.body_radius_m;
  if (worst < need - o.tolerance_m)
    return broken(source, "the route passes " + fixed3(worst - o.body_radius_m) + " m from an obstacle at (" + fixed3(worst_at.x) +
                              ", " + fixed3(worst_at.y) + "), less than the clearance " + fixed3(o.clearance_m) + " m");
  report.route_turn_radius_m = tightest_turn(w.route);
  if (report.route_turn_radius_m < o.min_turn_radius_m)
    return broken(source, "the route turns on a radius of " + fixed3(report.route_turn_radius_m) + " m, less than " +
                              fixed3(o.min_turn_radius_m) + " m");
  if (!w.in_goal(w.route.back())) return broken(source, "the route does not end in the goal");
  if (w.clearance(w.goal.centre) < need - o.tolerance_m) return broken(source, "the goal is too close to an obstacle");

  // Starts: at least 4, the first on the route's start pointing along it,
  // the others near it.
  if (w.starts.size() < 4) return broken(source, "needs at least 4 starts, has " + std::to_string(w.starts.size()));
  const Vec2 r0 = w.route[0];
  const Vec2 d0 = w.route[1] - w.route[0];
  const double h0 = std::atan2(d0.y, d0.x);
  for (std::size_t i = 0; i < w.starts.size(); ++i) {
    const sim::Pose& s = w.starts[i];
    const double off = sim::norm(Vec2{s.x_m, s.y_m} - r0);
    const double turn = std::abs(sim::wrap_rad(s.heading_rad - h0));
    const double max_off = i == 0 ? 0.002 : 0.3;
    const double max_turn = sim::deg_to_rad(i == 0 ? 0.05 : 15.0);
    if (off > max_off || turn > max_turn)
      return broken(source, "starts[" + std::to_string(i) + "] is " + fixed3(off) + " m and " + fixed3(sim::rad_to_deg(turn)) +
                                " deg off the start of the route");
  }

  // Drive it from every start. The follower must be able to turn as
  // tightly as the route at its cruise speed.
  const sim::BodySpec body;
  if (o.follower.speed_m_s / o.follower.max_turn_rate_rad_s > report.route_turn_radius_m)
    return broken(source, "the route follower cannot turn on the route's " + fixed3(report.route_turn_radius_m) + " m radius at " +
                              fixed3(o.follower.speed_m_s) + " m/s");
  for (std::size_t start = 0; start < w.starts.size(); ++start) {
    auto s = sim::Simulation::create(w, body, sim::SimOptions{}, o.seed + start);
    if (!s) return std::move(s).error();
    if (auto placed = s->place(w.starts[start]); !placed) return std::move(placed).error();
    s->set_motor_power(true);
    sim::RouteFollower follower(w, o.follower);
    sim::RunProgress progress(w);
    follower.reset(s->pose());
    progress.reset(s->pose());
    StartRun run;
    run.min_clearance_m = std::numeric_limits<double>::infinity();
    run.tightest_turn_m = std::numeric_limits<double>::infinity();
    double travelled = 0.0;
    Vec2 last{s->pose().x_m, s->pose().y_m};
    const int ticks = static_cast<int>(o.max_run_s * 20.0);
    int tick = 0;
    for (; tick < ticks && !progress.complete(); ++tick) {  // 20 Hz control
      s->advance_to(common::from_seconds(tick / 20.0));
      const Vec2 p{s->pose().x_m, s->pose().y_m};
      travelled += sim::norm(p - last);
      last = p;
      const auto wheels = sim::wheel_speeds(follower.update(s->pose()), body.wheel_radius_m, body.wheel_base_m);
      s->set_wheel_setpoints(wheels[0], wheels[1]);
      progress.update(p);
      run.min_clearance_m = std::min(run.min_clearance_m, w.clearance(p) - body.body_radius_m);
      if (travelled > 1.5) run.max_deviation_m = std::max(run.max_deviation_m, polyline_distance(w.route, p));
      const double v = s->linear_speed_m_s();
      const double turn_rate = std::abs(s->angular_speed_rad_s());
      if (v > 0.1 && turn_rate > 1e-3) run.tightest_turn_m = std::min(run.tightest_turn_m, v / turn_rate);
    }
    run.time_s = tick / 20.0;
    const std::string at = "start " + std::to_string(start) + ": ";
    if (!progress.complete())
      return broken(source, at + "the route follower did not complete the run in " + fixed3(o.max_run_s) + " s (waypoints " +
                                std::to_string(progress.passed()) + "/" + std::to_string(progress.required()) + ")");
    if (s->collision_count() != 0) return broken(source, at + "the route follower touched an obstacle");
    if (run.min_clearance_m < o.min_driven_clearance_m)
      return broken(source, at + "the route follower came within " + fixed3(run.min_clearance_m) + " m of an obstacle (at least " +
                                fixed3(o.min_driven_clearance_m) + " m wanted)");
    // From starts[0] there is no offset to correct: every turn is the route's.
    if (start == 0 && run.tightest_turn_m < o.min_turn_radius_m)
      return broken(source, at + "the route follower turned on a radius of " + fixed3(run.tightest_turn_m) + " m, less than " +
                                fixed3(o.min_turn_radius_m) + " m");
    report.runs.push_back(run);
  }
  return report;
}

}  // namespace worldgen
