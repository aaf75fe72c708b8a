// The four world families' generators (corridor, sbend, obstacles, room)
// and their parameter checks. Over 500 lines because each family is one
// draw function plus its refusals, and they share the geometry helpers at
// the top; one file keeps a family's rules next to the others'.

#include "tools/worldgen/families.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tools/worldgen/path.hpp"

namespace worldgen {

using sim::Vec2;

namespace {

// Geometry of the families (etc/worlds/README.md, "Generated families").
constexpr double kArcStepRad = sim::deg_to_rad(10.0);   // route arcs: one waypoint every 10 deg at most
constexpr double kWallArcStepRad = sim::deg_to_rad(15.0);  // wall arcs: one segment per 15 deg at most
constexpr double kRouteStepM = 1.0;        // straight route: one waypoint a metre
constexpr double kCorridorStartM = 0.8;    // route start from the closed end of a corridor
constexpr double kOpenEndM = 1.2;          // corridor walls run on past the goal
constexpr double kRoomStartXM = 0.8;       // route start from the west wall of a room
constexpr double kRoomGoalFromWallM = 0.8; // goal centre from the east wall
constexpr double kFirstStraightM = 0.6;    // obstacles: least straight before the first turn
constexpr double kLastStraightM = 0.2;     // obstacles: least straight after the last turn
constexpr double kTangentM = 0.05;         // obstacles: gap between a turning circle and a pass circle
constexpr double kPairGapM = 0.2;          // obstacles: pass circles of neighbours at least this far apart
constexpr double kRoomSlackMaxM = 2.0;     // obstacles: room length drawn up to this much above the need
constexpr double kObstacleOffsetM = 0.40;  // obstacles: centre at most this far off the centre line ...
// ... and at least this far, away from the side the route passes on (0.5 -
// 0.8 m more room on the pass side than on the other, well above the sonar
// noise).
// The geometry then decides the side (the route takes the wider gap), as an
// operator would: a reactive sonar policy can learn "the wider side", not a
// coin flip it cannot see, so a model taught in one world of the family can
// be driven in another.
constexpr double kObstacleMinOffsetM = 0.25;
constexpr Range kObstacleRoomWidth{3.8, 4.2};
constexpr Range kClutterRoomWidth{4.0, 5.0};
// room: the start is at least this far off the centre line, so the side the
// route merges to is plain to the side sonars (a 4 - 5 m room puts the
// nearer long wall 0.5 m or more closer than the farther).
constexpr double kRoomMinMergeM = 0.5;

std::string shortest(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
std::string num2(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

common::Error bad(const std::string& message) { return common::fail("bad_params", message); }
common::Error no_draw(const std::string& message) { return common::fail("draw", message); }

double sq(double v) { return v * v; }

const char* side_name(int side) { return side > 0 ? "left" : "right"; }

// Five starts at the beginning of the route: on it, `lateral_m` to either
// side, and turned by +-kStartTurnDeg.
std::vector<sim::Pose> starts_at(Vec2 p, double heading_rad, double lateral_m) {
  const Vec2 n{-std::sin(heading_rad), std::cos(heading_rad)};
  const double turn = sim::deg_to_rad(kStartTurnDeg);
  const Vec2 l = p + lateral_m * n;
  const Vec2 r = p - lateral_m * n;
  return {{p.x, p.y, heading_rad}, {l.x, l.y, heading_rad}, {r.x, r.y, heading_rad},
          {p.x, p.y, heading_rad + turn}, {p.x, p.y, heading_rad - turn}};
}

std::vector<sim::Segment> polyline(const std::vector<Vec2>& pts) {
  std::vector<sim::Segment> out;
  for (std::size_t i = 0; i + 1 < pts.size(); ++i) out.push_back({pts[i], pts[i + 1]});
  return out;
}

std::vector<sim::Segment> box(double length_m, double width_m) {
  return {{{0, 0}, {length_m, 0}}, {{length_m, 0}, {length_m, width_m}}, {{length_m, width_m}, {0, width_m}},
          {{0, width_m}, {0, 0}}};
}

double segment_distance(const sim::Segment& a, const sim::Segment& b) {
  return std::min({sim::distance(a.a, b), sim::distance(a.b, b), sim::distance(b.a, a), sim::distance(b.b, a)});
}

// ---- corridor and sbend: a constant-width corridor round a centre line ----

// The corridor along `centre` (which starts at the closed end), the route
// from kCorridorStartM in to kOpenEndM before the end.
Candidate corridor_world(const std::string& name, const Path& centre, double width_m) {
  Candidate c;
  sim::World& w = c.world;
  w.name = name;
  const auto left = centre.offset(width_m / 2.0, kWallArcStepRad);
  const auto right = centre.offset(-width_m / 2.0, kWallArcStepRad);
  w.walls.push_back({left.front(), right.front()});  // the closed end behind the starts
  for (const auto& s : polyline(left)) w.walls.push_back(s);
  for (const auto& s : polyline(right)) w.walls.push_back(s);
  w.route = centre.sample(kCorridorStartM, centre.length() - kOpenEndM, kRouteStepM, kArcStepRad);
  w.goal = {w.route.back(), kGoalRadiusM};
  // Starts stay 0.25 m clear of the walls in the narrowest corridors.
  const double lateral = std::min(kStartLateralM, width_m / 2.0 - 2.0 * kBodyRadiusM);
  w.starts = starts_at(w.route.front(), centre.heading_at(kCorridorStartM), lateral);
  return c;
}

// The arc radius for a corridor of this width: the centre line is concentric
// with the rounded inner wall (a sharp inner corner from 1.8 m up).
double corridor_turn_radius(double width_m) { return std::max(kDrawTurnRadiusM, width_m / 2.0); }

common::Result<Candidate> draw_corridor(const Params& p, const std::string& name, Rng& rng) {
  const double width = rng.quantized(p.width_m.min, p.width_m.max, 0.01);
  const double turn = rng.quantized(p.turn_deg.min, p.turn_deg.max, 1.0);
  const int side = rng.sign();
  const double leg1 = rng.quantized(3.0, 3.5, 0.05);
  const double leg2 = rng.quantized(2.8, 3.2, 0.05);
  const double radius = corridor_turn_radius(width);
  Path centre({width / 2.0, 0.0}, sim::deg_to_rad(90.0));
  centre.straight(leg1);
  centre.arc(radius, side * sim::deg_to_rad(turn));
  centre.straight(leg2 + kOpenEndM);
  Candidate c = corridor_world(name, centre, width);
  c.drawn["width_m"] = width;
  c.drawn["turn_deg"] = turn;
  c.drawn["turn_side"] = side_name(side);
  c.drawn["turn_radius_m"] = radius;
  c.drawn["leg1_m"] = leg1;
  c.drawn["leg2_m"] = leg2;
  return c;
}

common::Result<Candidate> draw_sbend(const Params& p, const std::string& name, Rng& rng) {
  const double width = rng.quantized(p.width_m.min, p.width_m.max, 0.01);
  const double turn1 = rng.quantized(p.turn_deg.min, p.turn_deg.max, 1.0);
  const double turn2 = rng.quantized(p.turn_deg.min, p.turn_deg.max, 1.0);
  const int side = rng.sign();
  const double leg1 = rng.quantized(2.5, 3.0, 0.05);
  const double mid = rng.quantized(1.0, 2.0, 0.05);
  const double leg3 = rng.quantized(2.5, 3.0, 0.05);
  const double radius = corridor_turn_radius(width);
  Path centre({width / 2.0, 0.0}, sim::deg_to_rad(90.0));
  centre.straight(leg1);
  centre.arc(radius, side * sim::deg_to_rad(turn1));
  centre.straight(mid);
  centre.arc(radius, -side * sim::deg_to_rad(turn2));
  centre.straight(leg3 + kOpenEndM);
  Candidate c = corridor_world(name, centre, width);
  c.drawn["width_m"] = width;
  c.drawn["turns_deg"] = {turn1, turn2};
  c.drawn["turn_sides"] = {side_name(side), side_name(-side)};
  c.drawn["turn_radius_m"] = radius;
  c.drawn["legs_m"] = {leg1, mid, leg3};
  return c;
}

// ---- obstacles: a room, round obstacles passed on either side ----

struct Obstacle {
  double x = 0.0;       // [m]
  double offset = 0.0;  // [m] from the centre line, + to the left of travel (north)
  double radius = 0.0;  // [m]
  int side = 1;         // +1: the route passes on its left (north), -1 on its right
};

// Radius of the circle the route follows round an obstacle.
double pass_radius(double radius_m, double clearance_m) { return radius_m + kBodyRadiusM + clearance_m + kDesignMarginM; }

// x distance from an obstacle's centre to where the turning circle that
// brings the route off (or back to) the centre line touches that line.
double turn_in_dx(const Obstacle& o, double clearance_m) {
  const double d = pass_radius(o.radius, clearance_m);
  return std::sqrt(sq(kDrawTurnRadiusM + d + kTangentM) - sq(o.side * kDrawTurnRadiusM - o.offset));
}

// Least x distance between the centres of neighbouring obstacles.
double pair_dx(const Obstacle& a, const Obstacle& b, double clearance_m) {
  const double e = pass_radius(a.radius, clearance_m) + pass_radius(b.radius, clearance_m) + kPairGapM;
  return std::sqrt(std::max(0.0, sq(e) - sq(b.offset - a.offset)));
}

// Room length the obstacles need with no slack anywhere (x positions ignored).
double needed_length(const std::vector<Obstacle>& obs, double clearance_m) {
  double x = kRoomStartXM + kFirstStraightM + turn_in_dx(obs.front(), clearance_m);
  for (std::size_t i = 0; i + 1 < obs.size(); ++i) x += pair_dx(obs[i], obs[i + 1], clearance_m);
  return x + turn_in_dx(obs.back(), clearance_m) + kLastStraightM + kRoomGoalFromWallM;
}

// The guide circles of the route round placed obstacles (etc/worlds/README.md).
common::Result<std::vector<Guide>> obstacle_guides(const std::vector<Obstacle>& obs, double line_y, double clearance_m) {
  const double r = kDrawTurnRadiusM;
  std::vector<Guide> g;
  auto turning = [&](double x, int side) { return Guide{{x, line_y + side * r}, r, side}; };
  g.push_back(turning(obs.front().x - turn_in_dx(obs.front(), clearance_m), obs.front().side));
  for (std::size_t i = 0; i < obs.size(); ++i) {
    const Obstacle& o = obs[i];
    const double d = pass_radius(o.radius, clearance_m);
    g.push_back(Guide{{o.x, line_y + o.offset}, d, -o.side});
    if (i + 1 == obs.size()) break;
    const Obstacle& n = obs[i + 1];
    if (n.side != o.side) continue;  // the common tangent crosses the centre line
    // Same side: dip towards the centre line on a circle touching both pass
    // circles, or, when they are too far apart for one, all the way back.
    const Vec2 a{o.x, line_y + o.offset};
    const Vec2 b{n.x, line_y + n.offset};
    const double ra = d + r + kTangentM;
    const double rb = pass_radius(n.radius, clearance_m) + r + kTangentM;
    const double ab = sim::norm(b - a);
    if (ab <= ra + rb) {
      const double along = (sq(ab) + sq(ra) - sq(rb)) / (2.0 * ab);
      const double h = std::sqrt(std::max(0.0, sq(ra) - sq(along)));
      const Vec2 u = (1.0 / ab) * (b - a);
      const Vec2 left{-u.y, u.x};
      g.push_back(Guide{a + along * u + (o.side * h) * left, r, o.side});
    } else {
      g.push_back(turning(o.x + turn_in_dx(o, clearance_m), o.side));
      g.push_back(turning(n.x - turn_in_dx(n, clearance_m), n.side));
    }
  }
  g.push_back(turning(obs.back().x + turn_in_dx(obs.back(), clearance_m), obs.back().side));
  return g;
}

common::Result<Candidate> draw_obstacles(const Params& p, const std::string& name, Rng& rng) {
  const double c = p.clearance_m;
  const int n = rng.integer(static_cast<int>(p.obstacles.min), static_cast<int>(p.obstacles.max));
  const double width = rng.quantized(kObstacleRoomWidth.min, kObstacleRoomWidth.max, 0.05);
  const double line_y = width / 2.0;
  // Highest a pass may reach off the centre line and keep the clearance to the side wall.
  const double pass_limit = line_y - kBodyRadiusM - c;
  std::vector<Obstacle> obs(static_cast<std::size_t>(n));
  const bool alternate = p.family == "slalom";
  for (auto& o : obs) {
    o.radius = rng.quantized(p.radius_m.min, p.radius_m.max, 0.01);
    o.side = rng.sign();
    // The slalom: each obstacle passed on the other side than the one before.
    if (alternate && &o != &obs.front()) o.side = -(&o - 1)->side;
    // Off the centre line away from the pass side: the pass side is the wider gap.
    o.offset = -o.side * rng.quantized(kObstacleMinOffsetM, kObstacleOffsetM, 0.01);
    const double room = pass_limit - pass_radius(o.radius, c);
    if (o.side * o.offset > room + 1e-9 || std::abs(o.offset) > kObstacleOffsetM + 1e-9)
      return no_draw("an obstacle of radius " + shortest(o.radius) + " m cannot be passed in a " + shortest(width) + " m wide room");
  }
  const double need = needed_length(obs, c);
  const double lo = std::ceil(std::max(p.length_m.min, need) * 20.0 - 1e-9) / 20.0;
  if (lo > p.length_m.max + 1e-9)
    return no_draw(std::to_string(n) + " obstacles need a room " + num2(need) + " m long (--length-max " + shortest(p.length_m.max) + ")");
  const double hi = std::max(lo, std::min(p.length_m.max, need + kRoomSlackMaxM));
  const double length = rng.quantized(lo, hi, 0.05);
  // Share the slack between the gaps: before the first obstacle, between
  // neighbours, after the last.
  std::vector<double> weight(static_cast<std::size_t>(n) + 1);
  double total = 0.0;
  for (auto& w : weight) total += (w = rng.uniform(0.5, 1.5));
  const double slack = std::max(0.0, length - need);
  double x = kRoomStartXM + kFirstStraightM + slack * weight[0] / total + turn_in_dx(obs[0], c);
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (i > 0) x += pair_dx(obs[i - 1], obs[i], c) + slack * weight[i] / total;
    obs[i].x = std::floor(x * 100.0) / 100.0;  // rounding down only moves slack to the end
    x = obs[i].x;
  }
  auto guides = obstacle_guides(obs, line_y, c);
  if (!guides) return std::move(guides).error();
  const double goal_x = length - kRoomGoalFromWallM;
  auto chain = chain_path(kRoomStartXM, line_y, *guides, goal_x, sim::deg_to_rad(200.0));
  if (!chain.path) return no_draw(chain.reason);
  Candidate cand;
  sim::World& w = cand.world;
  w.name = name;
  w.walls = box(length, width);
  for (const auto& o : obs) w.circles.push_back({{o.x, line_y + o.offset}, o.radius});
  w.route = chain.path->sample(0.0, chain.path->length(), kRouteStepM, kArcStepRad);
  w.goal = {w.route.back(), kGoalRadiusM};
  w.starts = starts_at(w.route.front(), 0.0, kStartLateralM);
  cand.drawn["room_length_m"] = length;
  cand.drawn["room_width_m"] = width;
  cand.drawn["obstacle_count"] = n;
  auto list = nlohmann::ordered_json::array();
  for (const auto& o : obs) {
    nlohmann::ordered_json j;
    j["x_m"] = o.x;
    j["offset_m"] = o.offset;
    j["radius_m"] = o.radius;
    j["side"] = side_name(o.side);
    list.push_back(j);
  }
  cand.drawn["obstacles"] = list;
  return cand;
}

// ---- room: clutter off a route that merges to the room's middle ----

common::Result<Candidate> draw_room(const Params& p, const std::string& name, Rng& rng) {
  const double c = p.clearance_m;
  const double length = rng.quantized(p.length_m.min, p.length_m.max, 0.05);
  const double width = rng.quantized(kClutterRoomWidth.min, kClutterRoomWidth.max, 0.05);
  // The route starts off the room's centre line and merges onto it: a turn
  // towards the middle, a straight, the same turn back, then straight on
  // along the centre line to the goal. Where it turns is the geometry's
  // (the robot starts nearer one long wall, which the side sonars see), not
  // a coin flip: a route turning to a side drawn at random would ask two
  // worlds that look alike to the robot for opposite turns, and no policy
  // taught in one could be driven in the other (etc/worlds/README.md).
  const double deg = rng.quantized(p.turn_deg.min, p.turn_deg.max, 1.0);
  const int merge_side = rng.sign();  // +1: the start is south of the middle and the route turns left (north) first
  const double r1 = rng.quantized(1.0, 2.0, 0.05);
  const double r2 = rng.quantized(1.0, 2.0, 0.05);
  const double between = rng.quantized(0.5, 1.5, 0.05);
  const double theta = sim::deg_to_rad(deg);
  const double merge = (r1 + r2) * (1.0 - std::cos(theta)) + between * std::sin(theta);  // [m] y gained
  const double merge_dx = (r1 + r2) * std::sin(theta) + between * std::cos(theta);      // [m] x it takes
  if (merge < kRoomMinMergeM)
    return no_draw("the merge to the middle is " + num2(merge) + " m, less than " + shortest(kRoomMinMergeM) + " m");
  const double band_lo = kBodyRadiusM + c + kDesignMarginM;
  const double y0 = width / 2.0 - merge_side * merge;
  if (y0 < band_lo || y0 > width - band_lo) return no_draw("the merge does not fit across the room");
  // The first straight: at least 1 m, leaving at least 0.8 m of straight on
  // the centre line before the goal. Drawn uniformly in between.
  constexpr double kFirstMin = 1.0;
  constexpr double kLastMin = 0.8;
  const double goal_x = length - kRoomGoalFromWallM;
  const double first_max = goal_x - kRoomStartXM - merge_dx - kLastMin;
  if (first_max < kFirstMin) return no_draw("the merge leaves no straight run to the goal");
  const double first = rng.quantized(kFirstMin, first_max, 0.01);
  Path path({kRoomStartXM, std::round(y0 * 100.0) / 100.0}, 0.0);
  path.straight(first);
  path.arc(r1, merge_side * theta);
  path.straight(between);
  path.arc(r2, -merge_side * theta);
  path.straight(goal_x - path.end().x);

  Candidate cand;
  sim::World& w = cand.world;
  w.name = name;
  w.walls = box(length, width);
  w.route = path.sample(0.0, path.length(), kRouteStepM, kArcStepRad);
  w.goal = {w.route.back(), kGoalRadiusM};
  w.starts = starts_at(w.route.front(), 0.0, kStartLateralM);

  // Clutter: circles beside the route and stubs off the long walls, all
  // clear of the route by the clearance (and a margin), of each other and
  // of the starts.
  const int items = rng.integer(static_cast<int>(p.clutter.min), static_cast<int>(p.clutter.max));
  const double keep = kBodyRadiusM + c + kDesignMarginM;  // route to any clutter
  std::vector<sim::Segment> stubs;
  auto list = nlohmann::ordered_json::array();
  for (int item = 0; item < items; ++item) {
    const bool circle = rng.sign() > 0;
    bool placed = false;
    for (int tries = 0; tries < 50 && !placed; ++tries) {
      if (circle) {
        const double r = rng.quantized(p.radius_m.min, p.radius_m.max, 0.01);
        const double s = rng.uniform(1.2, path.length() - 1.0);
        const int side = rng.sign();
        const double d = rng.uniform(r + keep + 0.05, r + keep + 1.0);
        const double h = path.heading_at(s);
        Vec2 q = path.point_at(s) + (side * d) * Vec2{-std::sin(h), std::cos(h)};
        q = {std::round(q.x * 100.0) / 100.0, std::round(q.y * 100.0) / 100.0};
        bool ok = polyline_distance(w.route, q) >= r + keep && q.x >= r + 0.1 && q.x <= length - r - 0.1 &&
                  q.y >= r + 0.1 && q.y <= width - r - 0.1;
        for (const auto& o : w.circles) ok = ok && sim::norm(q - o.centre) >= r + o.radius_m + 0.4;
        for (const auto& st : stubs) ok = ok && sim::distance(q, st) >= r + 0.4;
        for (const auto& st : w.starts) ok = ok && sim::norm(q - Vec2{st.x_m, st.y_m}) >= r + kBodyRadiusM + 0.3;
        if (!ok) continue;
        w.circles.push_back({q, r});
        nlohmann::ordered_json j;
        j["kind"] = "circle";
        j["x_m"] = q.x;
        j["y_m"] = q.y;
        j["radius_m"] = r;
        list.push_back(j);
        placed = true;
      } else {
        const bool south = rng.sign() > 0;
        const double x = rng.quantized(1.5, length - 1.5, 0.01);
        const double l = rng.quantized(0.4, 1.0, 0.05);
        const sim::Segment st = south ? sim::Segment{{x, 0.0}, {x, l}} : sim::Segment{{x, width}, {x, width - l}};
        bool ok = true;
        for (std::size_t i = 0; i + 1 < w.route.size() && ok; ++i)
          ok = segment_distance(st, sim::Segment{w.route[i], w.route[i + 1]}) >= keep;
        for (const auto& o : w.circles) ok = ok && sim::distance(o.centre, st) >= o.radius_m + 0.4;
        for (const auto& other : stubs) ok = ok && segment_distance(st, other) >= 0.4;
        if (!ok) continue;
        stubs.push_back(st);
        nlohmann::ordered_json j;
        j["kind"] = "stub";
        j["wall"] = south ? "south" : "north";
        j["x_m"] = x;
        j["length_m"] = l;
        list.push_back(j);
        placed = true;
      }
    }
    if (!placed) return no_draw("no room for clutter item " + std::to_string(item));
  }
  for (const auto& st : stubs) w.walls.push_back(st);
  cand.drawn["room_length_m"] = length;
  cand.drawn["room_width_m"] = width;
  cand.drawn["first_straight_m"] = first;
  cand.drawn["between_m"] = between;
  cand.drawn["merge_m"] = std::round(merge * 1000.0) / 1000.0;
  cand.drawn["merge_side"] = side_name(merge_side);
  auto tj = nlohmann::ordered_json::array();
  for (const auto& [r, sd] : {std::pair{r1, merge_side}, std::pair{r2, -merge_side}}) {
    nlohmann::ordered_json j;
    j["turn_deg"] = deg;
    j["side"] = side_name(sd);
    j["radius_m"] = r;
    tj.push_back(j);
  }
  cand.drawn["turns"] = tj;
  cand.drawn["clutter_count"] = items;
  cand.drawn["clutter"] = list;
  return cand;
}

bool in_list(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

common::Result<void> check_range(const Range& r, const std::string& flag, const std::string& unit) {
  if (!std::isfinite(r.min) || !std::isfinite(r.max)) return bad("--" + flag + "-min/--" + flag + "-max: must be finite numbers");
  if (r.min > r.max)
    return bad("--" + flag + "-min " + shortest(r.min) + unit + " is above --" + flag + "-max " + shortest(r.max) + unit +
               ": the range is empty");
  return {};
}

bool is_integer(double v) { return v == std::floor(v); }

}  // namespace

Params defaults_for(const std::string& family) {
  Params p;
  p.family = family;
  if (family == "sbend") {
    p.turn_deg = {45, 90};
  } else if (family == "obstacles") {
    p.length_m = {7.5, 13.0};
  } else if (family == "slalom") {
    p.length_m = {7.5, 13.0};
    p.obstacles = {2, 3};
  } else if (family == "room") {
    p.turn_deg = {15, 35};
    p.radius_m = {0.2, 0.5};
    p.length_m = {7.0, 9.0};
  }
  return p;
}

std::vector<std::string> families_using(const std::string& flag) {
  if (flag == "width") return {"corridor", "sbend"};
  if (flag == "turn") return {"corridor", "sbend", "room"};
  if (flag == "obstacles") return {"obstacles", "slalom"};
  if (flag == "radius") return {"obstacles", "room", "slalom"};
  if (flag == "length") return {"obstacles", "room", "slalom"};
  if (flag == "clutter") return {"room"};
  return {};
}

double min_room_length(int n, double radius_m, double clearance_m) {
  if (n < 1) return 0.0;
  // Best case: every obstacle offset away from its pass side as far as
  // allowed, neighbours on opposite sides offset apart.
  std::vector<Obstacle> obs(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < obs.size(); ++i) {
    obs[i].radius = radius_m;
    obs[i].side = i % 2 == 0 ? 1 : -1;
    obs[i].offset = -obs[i].side * kObstacleOffsetM;
  }
  return needed_length(obs, clearance_m);
}

common::Result<void> validate(const Params& p) {
  if (!in_list(kFamilies, p.family)) {
    std::string known;
    for (const auto& f : kFamilies) known += (known.empty() ? "" : ", ") + f;
    return bad("--family " + p.family + ": unknown family (known: " + known + ")");
  }
  if (p.count < 1) return bad("--count " + std::to_string(p.count) + ": must be at least 1");
  if (p.count > 100000) return bad("--count " + std::to_string(p.count) + ": at most 100000 worlds");
  if (p.attempts < 1) return bad("--attempts " + std::to_string(p.attempts) + ": must be at least 1");
  if (!(p.rotate_deg >= -360.0 && p.rotate_deg <= 360.0))
    return bad("--rotate-deg " + shortest(p.rotate_deg) + ": must be an angle in [-360, 360] deg");
  // Hundredths at most, so the world names (-r<A>) say the angle exactly.
  if (std::abs(p.rotate_deg * 100.0 - std::round(p.rotate_deg * 100.0)) > 1e-6)
    return bad("--rotate-deg " + shortest(p.rotate_deg) + ": at most two decimals (hundredths of a degree)");
  if (p.split && !(*p.split >= 0.0 && *p.split <= 1.0))
    return bad("--split " + shortest(*p.split) + ": must be a fraction in [0, 1] (the share of worlds in train/)");
  if (!(p.clearance_m >= 0.25 && p.clearance_m <= 1.0))
    return bad("--clearance " + shortest(p.clearance_m) + " m: must be in [0.25, 1] (the space between the robot's edge and any obstacle along the route; the shipped worlds keep 0.4)");
  const std::string& f = p.family;
  const double body = kBodyRadiusM;
  if (f == "corridor" || f == "sbend") {
    if (auto r = check_range(p.width_m, "width", " m"); !r) return r;
    if (p.width_m.min < 1.0)
      return bad("--width-min " + shortest(p.width_m.min) + " m: the robot is 0.5 m across and needs a corridor at least 1.0 m wide");
    const double need = 2.0 * (body + p.clearance_m);
    if (p.width_m.min < need - 1e-9)
      return bad("--width-min " + shortest(p.width_m.min) + " m: a corridor narrower than " + num2(need) +
                 " m leaves less than --clearance " + shortest(p.clearance_m) +
                 " m between the robot's edge and each wall when it drives on the centre line; raise --width-min or lower --clearance");
    if (p.width_m.max > 5.0) return bad("--width-max " + shortest(p.width_m.max) + " m: at most 5 m (the sonars see 3 m)");
  }
  if (f == "corridor" || f == "sbend" || f == "room") {
    if (auto r = check_range(p.turn_deg, "turn", " deg"); !r) return r;
    if (!(p.turn_deg.min > 0.0)) return bad("--turn-min " + shortest(p.turn_deg.min) + " deg: a turn must be in (0, 180) deg");
    if (!(p.turn_deg.max < 180.0)) return bad("--turn-max " + shortest(p.turn_deg.max) + " deg: a turn must be in (0, 180) deg");
    if (f == "room" && p.turn_deg.max > 60.0)
      return bad("--turn-max " + shortest(p.turn_deg.max) + " deg: the room family's turns are gentle, at most 60 deg (the route must still cross the room)");
  }
  if (f == "obstacles" || f == "room" || f == "slalom") {
    if (auto r = check_range(p.length_m, "length", " m"); !r) return r;
    if (f == "room" && p.length_m.min < 5.0)
      return bad("--length-min " + shortest(p.length_m.min) + " m: a room shorter than 5 m leaves no room for turns and clutter");
    if (auto r = check_range(p.radius_m, "radius", " m"); !r) return r;
    if (p.radius_m.min < 0.1) return bad("--radius-min " + shortest(p.radius_m.min) + " m: obstacles are at least 0.1 m in radius");
  }
  if (f == "obstacles" || f == "slalom") {
    if (auto r = check_range(p.obstacles, "obstacles", ""); !r) return r;
    if (f == "slalom" && p.obstacles.min < 2) return bad("--obstacles-min " + shortest(p.obstacles.min) + ": a slalom has at least 2 obstacles");
    if (!is_integer(p.obstacles.min) || !is_integer(p.obstacles.max)) return bad("--obstacles-min/--obstacles-max: must be whole numbers");
    if (p.obstacles.min < 1) return bad("--obstacles-min " + shortest(p.obstacles.min) + ": the obstacles family has at least 1 obstacle");
    // The widest pass allowed by the narrowest room (offset helping).
    const double limit = kObstacleRoomWidth.min / 2.0 - body - p.clearance_m + kObstacleOffsetM -
                         (body + p.clearance_m + kDesignMarginM);
    if (p.radius_m.max > limit + 1e-9)
      return bad("--radius-max " + shortest(p.radius_m.max) + " m: an obstacle larger than " + num2(limit) + " m cannot be passed with --clearance " +
                 shortest(p.clearance_m) + " m to it and to the side wall in a " + shortest(kObstacleRoomWidth.min) + " m wide room");
    for (const auto& [flag, n] : {std::pair{"--obstacles-min", p.obstacles.min}, std::pair{"--obstacles-max", p.obstacles.max}}) {
      const double need = min_room_length(static_cast<int>(n), p.radius_m.min, p.clearance_m);
      if (need > p.length_m.max + 1e-9)
        return bad(std::string(flag) + " " + shortest(n) + ": " + shortest(n) + " obstacles of radius >= --radius-min " + shortest(p.radius_m.min) +
                   " m need a room at least " + num2(need) + " m long to be passed with --clearance " + shortest(p.clearance_m) +
                   " m; --length-max is " + shortest(p.length_m.max) + " m");
    }
  }
  if (f == "room") {
    if (auto r = check_range(p.clutter, "clutter", ""); !r) return r;
    if (!is_integer(p.clutter.min) || !is_integer(p.clutter.max)) return bad("--clutter-min/--clutter-max: must be whole numbers");
    if (p.clutter.min < 0) return bad("--clutter-min " + shortest(p.clutter.min) + ": cannot be negative");
    if (p.clutter.max > 8) return bad("--clutter-max " + shortest(p.clutter.max) + ": at most 8 clutter items fit beside the route");
    if (p.radius_m.max > 0.8) return bad("--radius-max " + shortest(p.radius_m.max) + " m: room clutter is at most 0.8 m in radius");
  }
  return {};
}

common::Result<Candidate> draw(const Params& p, const std::string& name, Rng& rng) {
  if (p.family == "corridor") return draw_corridor(p, name, rng);
  if (p.family == "sbend") return draw_sbend(p, name, rng);
  if (p.family == "obstacles" || p.family == "slalom") return draw_obstacles(p, name, rng);
  if (p.family == "room") return draw_room(p, name, rng);
  return no_draw("unknown family " + p.family);
}

}  // namespace worldgen
