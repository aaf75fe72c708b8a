#include "tools/worldgen/worldgen.hpp"

#include "sim/geometry.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <filesystem>
#include <fstream>
#include <system_error>

namespace worldgen {

namespace {

namespace fs = std::filesystem;
using ojson = nlohmann::ordered_json;

// A number rounded to `decimals`, written as an integer when it is one.
ojson rounded(double v, int decimals) {
  const double scale = std::pow(10.0, decimals);
  double r = std::round(v * scale) / scale;
  if (r == 0.0) r = 0.0;  // no "-0"
  if (r == std::floor(r) && std::abs(r) < 1e9) return ojson(static_cast<long long>(r));
  return ojson(r);
}

std::string row(std::initializer_list<ojson> values) {
  std::string s = "[";
  bool first = true;
  for (const auto& v : values) {
    if (!first) s += ", ";
    s += v.dump();
    first = false;
  }
  return s + "]";
}

std::string list(const std::vector<std::string>& rows) {
  if (rows.empty()) return "[]";
  std::string s = "[\n";
  for (std::size_t i = 0; i < rows.size(); ++i) s += "    " + rows[i] + (i + 1 < rows.size() ? ",\n" : "\n");
  return s + "  ]";
}

ojson range(const Range& r) { return ojson::array({r.min, r.max}); }

ojson cm(double v) { return rounded(v, 2); }

// Writes `text` to `path` through a temporary file in the same folder.
common::Result<void> write_atomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return common::fail("io", tmp.string() + ": cannot create file");
    out << text;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      return common::fail("io", tmp.string() + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignore;
    fs::remove(tmp, ignore);
    return common::fail("io", path.string() + ": cannot rename into place: " + ec.message());
  }
  return {};
}

// w turned by `deg` about the origin, counter-clockwise: every point, and
// every start's heading. Distances, clearances and turn radii are unchanged,
// so a world passes the same checks turned (up to the file's rounding).
void rotate(sim::World& w, double deg) {
  const double rad = sim::deg_to_rad(deg);
  const double c = std::cos(rad), s = std::sin(rad);
  auto turn = [&](sim::Vec2& v) { v = {c * v.x - s * v.y, s * v.x + c * v.y}; };
  for (auto& seg : w.walls) {
    turn(seg.a);
    turn(seg.b);
  }
  for (auto& circle : w.circles) turn(circle.centre);
  for (auto& start : w.starts) {
    sim::Vec2 at{start.x_m, start.y_m};
    turn(at);
    start.x_m = at.x;
    start.y_m = at.y;
    start.heading_rad += rad;
  }
  for (auto& point : w.route) turn(point);
  turn(w.goal.centre);
}

}  // namespace

std::string world_json_text(const sim::World& w) {
  std::vector<std::string> walls, circles, starts, route;
  for (const auto& s : w.walls) walls.push_back(row({rounded(s.a.x, 3), rounded(s.a.y, 3), rounded(s.b.x, 3), rounded(s.b.y, 3)}));
  for (const auto& c : w.circles) circles.push_back(row({rounded(c.centre.x, 3), rounded(c.centre.y, 3), rounded(c.radius_m, 3)}));
  for (const auto& p : w.starts)
    starts.push_back(row({rounded(p.x_m, 3), rounded(p.y_m, 3), rounded(sim::wrap_deg(sim::rad_to_deg(p.heading_rad)), 2)}));
  for (const auto& p : w.route) route.push_back(row({rounded(p.x, 3), rounded(p.y, 3)}));
  std::string s = "{\n";
  s += "  \"name\": " + ojson(w.name).dump() + ",\n";
  s += "  \"walls\": " + list(walls) + ",\n";
  s += "  \"circles\": " + list(circles) + ",\n";
  s += "  \"starts\": " + list(starts) + ",\n";
  s += "  \"route\": " + list(route) + ",\n";
  s += "  \"goal\": " + row({rounded(w.goal.centre.x, 3), rounded(w.goal.centre.y, 3), rounded(w.goal.radius_m, 3)}) + ",\n";
  s += "  \"laps\": " + std::to_string(w.laps) + "\n";
  return s + "}\n";
}

std::string world_name(const Params& p, int index) {
  std::string name = p.family + "-s" + std::to_string(p.seed) + "-i" + std::to_string(index);
  // A turned world keeps its draw's name and says by how much it is turned
  // ("m" for minus; validate() allows at most two decimals, so the name is exact).
  if (p.rotate_deg != 0.0) {
    const std::string deg = rounded(std::abs(p.rotate_deg), 2).dump();
    name += (p.rotate_deg < 0.0 ? "-rm" : "-r") + deg;
  }
  return name;
}

common::Result<Generated> generate(const Params& p, const std::function<void(const std::string&)>& progress) {
  if (auto v = validate(p); !v) return std::move(v).error();
  CheckOptions check;
  check.clearance_m = p.clearance_m;
  const int train = p.split ? static_cast<int>(std::floor(*p.split * p.count + 0.5)) : 0;

  Generated g;
  if (p.split) g.folders = {"train", "test"};
  for (int i = 0; i < p.count; ++i) {
    GeneratedWorld gw;
    gw.index = i;
    gw.name = world_name(p, i);
    gw.split = !p.split ? "all" : (i < train ? "train" : "test");
    gw.file = (p.split ? gw.split + "/" : std::string()) + gw.name + ".json";
    const std::uint64_t seed = world_seed(p.family, p.seed, static_cast<std::uint64_t>(i));
    Rng rng(seed);
    check.seed = seed;
    std::string last_reason;
    for (int attempt = 1; attempt <= p.attempts; ++attempt) {
      auto cand = draw(p, gw.name, rng);
      if (!cand) {
        last_reason = cand.error().message;
        continue;
      }
      std::string text = world_json_text(cand->world);
      auto report = check_world_text(text, gw.file, check);
      if (!report) {
        last_reason = report.error().message;
        continue;
      }
      if (p.rotate_deg != 0.0) {
        // The draw is chosen unturned, so world i stays world i of the
        // unturned family; its turned copy must then pass the same checks
        // (the file's rounding and the follower's noise could differ).
        rotate(cand->world, p.rotate_deg);
        text = world_json_text(cand->world);
        auto turned = check_world_text(text, gw.file, check);
        if (!turned)
          return common::fail("no_world", gw.name + ": draw " + std::to_string(attempt) +
                                              " passes its checks but not turned by " + rounded(p.rotate_deg, 2).dump() +
                                              " deg: " + turned.error().message);
        report = std::move(turned);
      }
      gw.draws = attempt;
      gw.text = std::move(text);
      gw.drawn = std::move(cand->drawn);
      gw.report = std::move(report).value();
      break;
    }
    if (gw.draws == 0)
      return common::fail("no_world", gw.name + ": no draw passed the checks in " + std::to_string(p.attempts) +
                                          " attempts (--attempts); the last: " + last_reason);
    if (progress) progress(gw.file + ": ok (" + std::to_string(gw.draws) + (gw.draws == 1 ? " draw)" : " draws)"));
    g.worlds.push_back(std::move(gw));
  }

  // The manifest: how the set was made and every world in it.
  ojson m;
  m["generator"] = "worldgen";
  m["family"] = p.family;
  m["seed"] = p.seed;
  m["count"] = p.count;
  m["split"] = p.split ? ojson(*p.split) : ojson(nullptr);
  ojson params;
  params["clearance_m"] = p.clearance_m;
  for (const auto& [flag, r, unit] : {std::tuple{"width", p.width_m, "_m"}, std::tuple{"turn", p.turn_deg, "_deg"},
                                      std::tuple{"obstacles", p.obstacles, ""}, std::tuple{"radius", p.radius_m, "_m"},
                                      std::tuple{"length", p.length_m, "_m"}, std::tuple{"clutter", p.clutter, ""}}) {
    const auto users = families_using(flag);
    if (std::find(users.begin(), users.end(), p.family) == users.end()) continue;
    const bool whole = std::string(unit).empty();  // counts print as integers
    params[std::string(flag) + unit] = whole ? ojson::array({static_cast<long long>(r.min), static_cast<long long>(r.max)}) : range(r);
  }
  params["attempts"] = p.attempts;
  if (p.rotate_deg != 0.0) params["rotate_deg"] = p.rotate_deg;  // absent when not turned: older manifests unchanged
  m["parameters"] = params;
  ojson checks;
  checks["body_radius_m"] = check.body_radius_m;
  checks["route_clearance_m"] = check.clearance_m;
  checks["min_turn_radius_m"] = check.min_turn_radius_m;
  checks["min_driven_clearance_m"] = check.min_driven_clearance_m;
  checks["follower"] = {{"lookahead_m", check.follower.lookahead_m}, {"speed_m_s", check.follower.speed_m_s},
                        {"max_turn_rate_rad_s", check.follower.max_turn_rate_rad_s}};
  checks["noise_scale"] = 1.0;
  m["checks"] = checks;
  auto worlds = ojson::array();
  for (const auto& w : g.worlds) {
    ojson j;
    j["file"] = w.file;
    j["name"] = w.name;
    j["family"] = p.family;
    j["seed"] = p.seed;
    j["index"] = w.index;
    j["split"] = w.split;
    j["draws"] = w.draws;
    j["drawn"] = w.drawn;
    double clearance = 1e9, deviation = 0.0, longest = 0.0;
    for (const auto& r : w.report.runs) {
      clearance = std::min(clearance, r.min_clearance_m);
      deviation = std::max(deviation, r.max_deviation_m);
      longest = std::max(longest, r.time_s);
    }
    const double turn = w.report.runs.front().tightest_turn_m;  // from starts[0]
    ojson c;
    c["route_clearance_m"] = rounded(w.report.route_clearance_m, 3);
    c["route_turn_radius_m"] = rounded(w.report.route_turn_radius_m, 3);
    c["driven_clearance_m"] = cm(clearance);
    c["driven_max_deviation_m"] = cm(deviation);
    c["driven_tightest_turn_m"] = cm(turn);
    c["longest_run_s"] = rounded(longest, 1);
    j["check"] = c;
    worlds.push_back(j);
  }
  m["worlds"] = worlds;
  g.manifest_text = m.dump(2) + "\n";
  return g;
}

common::Result<void> write_out(const std::string& out_dir, const Generated& g) {
  const fs::path root(out_dir);
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root)) return common::fail("io", "--out-dir " + out_dir + ": cannot create the folder" + (ec ? ": " + ec.message() : ""));
  for (const auto& f : g.folders) {
    fs::create_directories(root / f, ec);
    if (ec) return common::fail("io", (root / f).string() + ": cannot create the folder: " + ec.message());
  }
  for (const auto& w : g.worlds) {
    const fs::path file = root / w.file;
    fs::create_directories(file.parent_path(), ec);
    if (ec) return common::fail("io", file.parent_path().string() + ": cannot create the folder: " + ec.message());
    if (auto r = write_atomically(file, w.text); !r) return r;
  }
  return write_atomically(root / "manifest.json", g.manifest_text);
}

}  // namespace worldgen
