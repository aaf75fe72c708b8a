#include "sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

namespace sim {

double World::clearance(Vec2 p) const noexcept {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& w : walls) best = std::min(best, distance(p, w));
  for (const auto& c : circles) best = std::min(best, distance(p, c));
  return best;
}

bool World::overlaps(Vec2 centre, double radius_m) const noexcept {
  for (const auto& w : walls)
    if (distance(centre, w) < radius_m) return true;
  for (const auto& c : circles)
    if (norm(centre - c.centre) < radius_m + c.radius_m) return true;
  return false;
}

bool World::in_goal(Vec2 p) const noexcept { return norm(p - goal.centre) <= goal.radius_m; }

double World::friction_at(Vec2 p, double fallback) const noexcept {
  for (auto it = floors.rbegin(); it != floors.rend(); ++it) {
    if (p.x >= it->min.x && p.x <= it->max.x && p.y >= it->min.y && p.y <= it->max.y) return it->friction_coefficient;
  }
  return friction_coefficient > 0.0 ? friction_coefficient : fallback;
}

double World::magnetic_offset_deg(Vec2 p) const noexcept {
  double sum = 0.0;
  for (const auto& z : magnetic_zones) {
    const double q = norm(p - z.centre) / z.radius_m;
    sum += z.offset_deg / (1.0 + q * q * q);
  }
  return sum;
}

namespace {

using json = nlohmann::json;

// Builds "<source>: <field>: <what>" errors; every parse step goes through it
// so the messages stay uniform.
struct Errors {
  std::string source;
  common::Error at(const std::string& field, const std::string& what) const {
    return common::fail("bad_world", source + ": " + field + ": " + what);
  }
};

std::string type_name(const json& j) {
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_null()) return "null";
  if (j.is_array()) return "a list";
  return "an object";
}

// Largest magnitude of any number in a world file (metres or degrees): far
// beyond any arena, small enough that squared distances stay exact-ish and
// finite.
constexpr double kMaxMagnitude = 1e6;

std::string fmt(double v);

// Reads a list of exactly `n` finite numbers described by `shape`
// (e.g. "[x1,y1,x2,y2]") into out.
common::Result<void> numbers(const Errors& e, const std::string& field, const json& j, std::size_t n,
                             const char* shape, double* out) {
  if (!j.is_array())
    return e.at(field, "expected " + std::to_string(n) + " numbers " + shape + ", got " + type_name(j));
  if (j.size() != n)
    return e.at(field, "expected " + std::to_string(n) + " numbers " + shape + ", got " + std::to_string(j.size()));
  for (std::size_t i = 0; i < n; ++i) {
    const json& v = j[i];
    if (!v.is_number())
      return e.at(field + "[" + std::to_string(i) + "]", "expected a number, got " + type_name(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) return e.at(field + "[" + std::to_string(i) + "]", "number is not finite");
    // Finite is not enough: the geometry squares differences of coordinates
    // and converts degrees with a multiplication, so values near the double
    // range overflow to inf/NaN, and a NaN distance passes the body check
    // below (found by tools/fuzz_world).
    if (std::abs(d) > kMaxMagnitude)
      return e.at(field + "[" + std::to_string(i) + "]", "out of range: |value| must be <= 1e6, got " + fmt(d));
    out[i] = d;
  }
  return {};
}

// A required-or-optional list of fixed-arity entries.
template <class F>
common::Result<void> each_entry(const Errors& e, const json& root, const char* key, bool required,
                                std::size_t min_count, F&& f) {
  if (!root.contains(key)) {
    if (required) return e.at(key, "missing (required)");
    return {};
  }
  const json& list = root.at(key);
  if (!list.is_array()) return e.at(key, "expected a list, got " + type_name(list));
  if (list.size() < min_count)
    return e.at(key, "expected at least " + std::to_string(min_count) + " entries, got " + std::to_string(list.size()));
  for (std::size_t i = 0; i < list.size(); ++i) {
    auto r = f(std::string(key) + "[" + std::to_string(i) + "]", list[i]);
    if (!r) return r;
  }
  return {};
}

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace

common::Result<World> parse_world(std::string_view json_text, std::string_view source, const WorldCheck& check) {
  const Errors e{std::string(source)};
  json root;
  try {
    root = json::parse(json_text.begin(), json_text.end());
  } catch (const json::parse_error& ex) {
    return common::fail("bad_world", std::string(source) + ": not valid JSON (byte " + std::to_string(ex.byte) +
                                         "): " + ex.what());
  } catch (const json::exception& ex) {
    // e.g. out_of_range 406: a number literal too large for a double.
    return common::fail("bad_world", std::string(source) + ": number out of range: " + ex.what());
  }
  if (!root.is_object()) return e.at("(top level)", "expected an object, got " + type_name(root));

  static const std::set<std::string> known = {"name", "walls", "circles", "starts", "route", "goal", "laps",
                                              "friction", "floors", "magnetic_zones"};
  for (const auto& item : root.items()) {
    if (!known.count(item.key()))
      return e.at(item.key(),
                  "unknown key (known: name, walls, circles, starts, route, goal, laps, friction, floors, magnetic_zones)");
  }

  World w;
  if (!root.contains("name")) return e.at("name", "missing (required)");
  if (!root["name"].is_string()) return e.at("name", "expected a string, got " + type_name(root["name"]));
  w.name = root["name"].get<std::string>();
  if (w.name.empty()) return e.at("name", "must not be empty");

  auto r = each_entry(e, root, "walls", true, 0, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[4];
    auto n = numbers(e, field, j, 4, "[x1,y1,x2,y2]", v);
    if (!n) return n;
    if (v[0] == v[2] && v[1] == v[3]) return e.at(field, "wall has zero length");
    w.walls.push_back(Segment{{v[0], v[1]}, {v[2], v[3]}});
    return {};
  });
  if (!r) return std::move(r).error();

  r = each_entry(e, root, "circles", false, 0, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[3];
    auto n = numbers(e, field, j, 3, "[x,y,r]", v);
    if (!n) return n;
    if (!(v[2] > 0.0)) return e.at(field, "radius must be > 0, got " + fmt(v[2]));
    w.circles.push_back(Circle{{v[0], v[1]}, v[2]});
    return {};
  });
  if (!r) return std::move(r).error();

  r = each_entry(e, root, "starts", true, 1, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[3];
    auto n = numbers(e, field, j, 3, "[x,y,heading_deg]", v);
    if (!n) return n;
    w.starts.push_back(Pose{v[0], v[1], deg_to_rad(v[2])});
    return {};
  });
  if (!r) return std::move(r).error();

  r = each_entry(e, root, "route", true, 2, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[2];
    auto n = numbers(e, field, j, 2, "[x,y]", v);
    if (!n) return n;
    w.route.push_back(Vec2{v[0], v[1]});
    return {};
  });
  if (!r) return std::move(r).error();

  if (!root.contains("goal")) return e.at("goal", "missing (required)");
  {
    double v[3];
    auto n = numbers(e, "goal", root["goal"], 3, "[x,y,r]", v);
    if (!n) return std::move(n).error();
    if (!(v[2] > 0.0)) return e.at("goal", "radius must be > 0, got " + fmt(v[2]));
    w.goal = Goal{{v[0], v[1]}, v[2]};
  }

  if (root.contains("laps")) {
    const json& l = root["laps"];
    if (!l.is_number_integer()) return e.at("laps", "expected an integer >= 1, got " + type_name(l));
    const auto laps = l.get<std::int64_t>();
    if (laps < 1 || laps > 1000) return e.at("laps", "expected an integer in 1..1000, got " + std::to_string(laps));
    w.laps = static_cast<int>(laps);
  }

  // A tyre on a floor: above 2 is no floor (rubber on dry concrete is
  // about 1); 0 would mean no grip at all, which the physics cannot drive on.
  const auto friction_ok = [](double mu) { return mu > 0.0 && mu <= 2.0; };
  if (root.contains("friction")) {
    const json& f = root["friction"];
    if (!f.is_number()) return e.at("friction", "expected a number, got " + type_name(f));
    const double mu = f.get<double>();
    if (!friction_ok(mu)) return e.at("friction", "tyre friction coefficient must be in (0, 2], got " + fmt(mu));
    w.friction_coefficient = mu;
  }
  r = each_entry(e, root, "floors", false, 0, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[5];
    auto n = numbers(e, field, j, 5, "[x1,y1,x2,y2,friction]", v);
    if (!n) return n;
    if (!(v[2] > v[0] && v[3] > v[1])) return e.at(field, "expected x1 < x2 and y1 < y2 (the lower-left corner first)");
    if (!friction_ok(v[4])) return e.at(field + "[4]", "tyre friction coefficient must be in (0, 2], got " + fmt(v[4]));
    w.floors.push_back(FloorPatch{{v[0], v[1]}, {v[2], v[3]}, v[4]});
    return {};
  });
  if (!r) return std::move(r).error();
  r = each_entry(e, root, "magnetic_zones", false, 0, [&](const std::string& field, const json& j) -> common::Result<void> {
    double v[4];
    auto n = numbers(e, field, j, 4, "[x,y,offset_deg,radius_m]", v);
    if (!n) return n;
    if (std::abs(v[2]) > 180.0) return e.at(field + "[2]", "offset must be within -180 .. 180 deg, got " + fmt(v[2]));
    if (!(v[3] > 0.0)) return e.at(field + "[3]", "radius must be > 0, got " + fmt(v[3]));
    w.magnetic_zones.push_back(MagneticZone{{v[0], v[1]}, v[2], v[3]});
    return {};
  });
  if (!r) return std::move(r).error();

  // Places the robot must be able to stand on.
  const double body = std::max(0.0, check.body_radius_m);
  for (std::size_t i = 0; i < w.starts.size(); ++i) {
    const Vec2 p{w.starts[i].x_m, w.starts[i].y_m};
    if (w.overlaps(p, body) || w.clearance(p) <= 0.0)
      return e.at("starts[" + std::to_string(i) + "]",
                  "a robot of radius " + fmt(body) + " m at (" + fmt(p.x) + ", " + fmt(p.y) +
                      ") overlaps an obstacle (clearance " + fmt(w.clearance(p)) + " m)");
  }
  for (std::size_t i = 0; i < w.route.size(); ++i) {
    const Vec2 p = w.route[i];
    if (w.overlaps(p, body) || w.clearance(p) <= 0.0)
      return e.at("route[" + std::to_string(i) + "]",
                  "a robot of radius " + fmt(body) + " m at (" + fmt(p.x) + ", " + fmt(p.y) +
                      ") overlaps an obstacle (clearance " + fmt(w.clearance(p)) + " m)");
  }
  if (w.clearance(w.goal.centre) <= 0.0) return e.at("goal", "goal centre lies inside an obstacle");
  return w;
}

common::Result<World> load_world(const std::string& path, const WorldCheck& check) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return common::fail("io", path + ": cannot open world file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return common::fail("io", path + ": read error");
  return parse_world(text.str(), path, check);
}

}  // namespace sim
