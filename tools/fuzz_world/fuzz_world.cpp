// libFuzzer target for the world file loader (sim::parse_world,
// etc/worlds/README.md). Oracles (abort on violation):
//  - a rejected file gets code "bad_world" and a message that starts with the
//    file's name, i.e. names what is wrong instead of throwing or crashing;
//  - an accepted world keeps the promises of the format: a non-empty name,
//    >= 1 start, >= 2 route points, goal radius > 0, laps in 1..1000, every
//    number finite, and every start and route point leaves room for the body
//    (the clearance check must not be defeated by overflow or NaN);
//  - written back as JSON and loaded again it is the same world (headings
//    within rounding: the file holds degrees, the World radians).
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "sim/world.hpp"
#include "tools/fuzz_common/fuzz_check.hpp"

namespace {

using fuzz::require;
using nlohmann::json;

constexpr std::string_view kSource = "fuzz.json";
constexpr double kBody = 0.25;

bool finite(sim::Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// The body check itself, obstacle by obstacle: World::clearance() takes a
// minimum, which a NaN distance (geometry that overflowed) would slip past.
void require_room(const sim::World& w, sim::Vec2 p, const char* what) {
  for (const auto& s : w.walls) {
    const double d = sim::distance(p, s);
    require(!std::isnan(d) && d >= kBody, what);
  }
  for (const auto& c : w.circles) {
    const double d = sim::distance(p, c);
    require(!std::isnan(d) && d >= kBody, what);
  }
}

void check_promises(const sim::World& w) {
  require(!w.name.empty(), "name is not empty");
  require(!w.starts.empty(), "at least one start");
  require(w.route.size() >= 2, "at least two route points");
  require(w.laps >= 1 && w.laps <= 1000, "laps in 1..1000");
  require(finite(w.goal.centre) && std::isfinite(w.goal.radius_m) && w.goal.radius_m > 0, "goal finite, r > 0");
  for (const auto& s : w.walls) require(finite(s.a) && finite(s.b), "walls finite");
  for (const auto& c : w.circles) require(finite(c.centre) && std::isfinite(c.radius_m) && c.radius_m > 0, "circles");
  require(w.friction_coefficient == 0.0 || (w.friction_coefficient > 0.0 && w.friction_coefficient <= 2.0), "friction in (0, 2]");
  for (const auto& f : w.floors)
    require(finite(f.min) && finite(f.max) && f.min.x < f.max.x && f.min.y < f.max.y && f.friction_coefficient > 0.0 &&
                f.friction_coefficient <= 2.0,
            "floors: a patch with its corners in order, friction in (0, 2]");
  for (const auto& z : w.magnetic_zones)
    require(finite(z.centre) && std::abs(z.offset_deg) <= 180.0 && z.radius_m > 0.0, "magnetic zones: |offset| <= 180, r > 0");
  for (const auto& p : w.starts) {
    require(std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.heading_rad), "starts finite");
    require_room(w, {p.x_m, p.y_m}, "every start leaves room for the body");
  }
  for (const auto& p : w.route) {
    require(finite(p), "route finite");
    require_room(w, p, "every route point leaves room for the body");
  }
}

// The World back in the file format (what worldgen writes, without its
// rounding): doubles are written shortest-exact by nlohmann::json.
std::string to_text(const sim::World& w) {
  json j;
  j["name"] = w.name;
  j["walls"] = json::array();
  for (const auto& s : w.walls) j["walls"].push_back({s.a.x, s.a.y, s.b.x, s.b.y});
  j["circles"] = json::array();
  for (const auto& c : w.circles) j["circles"].push_back({c.centre.x, c.centre.y, c.radius_m});
  j["starts"] = json::array();
  for (const auto& p : w.starts) j["starts"].push_back({p.x_m, p.y_m, sim::rad_to_deg(p.heading_rad)});
  j["route"] = json::array();
  for (const auto& p : w.route) j["route"].push_back({p.x, p.y});
  j["goal"] = {w.goal.centre.x, w.goal.centre.y, w.goal.radius_m};
  j["laps"] = w.laps;
  if (w.friction_coefficient > 0.0) j["friction"] = w.friction_coefficient;
  j["floors"] = json::array();
  for (const auto& f : w.floors) j["floors"].push_back({f.min.x, f.min.y, f.max.x, f.max.y, f.friction_coefficient});
  j["magnetic_zones"] = json::array();
  for (const auto& z : w.magnetic_zones) j["magnetic_zones"].push_back({z.centre.x, z.centre.y, z.offset_deg, z.radius_m});
  return j.dump();
}

bool same_point(sim::Vec2 a, sim::Vec2 b) { return a.x == b.x && a.y == b.y; }

void check_round_trip(const sim::World& a, const sim::World& b) {
  require(a.name == b.name && a.laps == b.laps, "name and laps survive a round trip");
  require(a.walls.size() == b.walls.size() && a.circles.size() == b.circles.size() &&
              a.starts.size() == b.starts.size() && a.route.size() == b.route.size(),
          "list sizes survive a round trip");
  for (std::size_t i = 0; i < a.walls.size(); ++i)
    require(same_point(a.walls[i].a, b.walls[i].a) && same_point(a.walls[i].b, b.walls[i].b), "walls exact");
  for (std::size_t i = 0; i < a.circles.size(); ++i)
    require(same_point(a.circles[i].centre, b.circles[i].centre) && a.circles[i].radius_m == b.circles[i].radius_m,
            "circles exact");
  for (std::size_t i = 0; i < a.starts.size(); ++i) {
    require(a.starts[i].x_m == b.starts[i].x_m && a.starts[i].y_m == b.starts[i].y_m, "start positions exact");
    const double h = a.starts[i].heading_rad;
    require(std::abs(h - b.starts[i].heading_rad) <= 1e-12 * std::max(1.0, std::abs(h)), "start headings");
  }
  for (std::size_t i = 0; i < a.route.size(); ++i) require(same_point(a.route[i], b.route[i]), "route exact");
  require(same_point(a.goal.centre, b.goal.centre) && a.goal.radius_m == b.goal.radius_m, "goal exact");
  require(a.friction_coefficient == b.friction_coefficient, "friction exact");
  require(a.floors.size() == b.floors.size() && a.magnetic_zones.size() == b.magnetic_zones.size(),
          "floors and zones survive a round trip");
  for (std::size_t i = 0; i < a.floors.size(); ++i)
    require(same_point(a.floors[i].min, b.floors[i].min) && same_point(a.floors[i].max, b.floors[i].max) &&
                a.floors[i].friction_coefficient == b.floors[i].friction_coefficient,
            "floors exact");
  for (std::size_t i = 0; i < a.magnetic_zones.size(); ++i)
    require(same_point(a.magnetic_zones[i].centre, b.magnetic_zones[i].centre) &&
                a.magnetic_zones[i].offset_deg == b.magnetic_zones[i].offset_deg &&
                a.magnetic_zones[i].radius_m == b.magnetic_zones[i].radius_m,
            "magnetic zones exact");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto world = sim::parse_world(text, kSource, sim::WorldCheck{kBody});
  if (!world) {
    require(world.error().code == "bad_world", "a rejected world has code bad_world");
    require(fuzz::names_source(world.error().message, kSource), "the error names the file");
    return 0;
  }
  check_promises(*world);
  const std::string again = to_text(*world);
  auto reloaded = sim::parse_world(again, kSource, sim::WorldCheck{kBody});
  if (!reloaded) std::fprintf(stderr, "reload failed: %s\n", reloaded.error().message.c_str());
  require(static_cast<bool>(reloaded), "an accepted world, written back, loads again");
  check_round_trip(*world, *reloaded);
  return 0;
}
