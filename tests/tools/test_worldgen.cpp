// worldgen: the same seed gives the same bytes, every family's worlds load
// and are driven to the goal from every start, the drawn parameters stay in
// their ranges (checked on the geometry, not only the manifest), impossible
// parameters are refused naming the flag and nothing is written, and the
// split puts the right worlds in train/ and test/.

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"
#include "tools/worldgen/path.hpp"
#include "tools/worldgen/rng.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/worldgen/worldgen.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kBin = std::string(OBMS_BINARY_DIR) + "/bin/worldgen";

struct CliRun {
  int status = -1;
  std::string out;  // stdout and stderr together
};

CliRun run(const std::string& args) {
  CliRun r;
  FILE* p = ::popen((kBin + " " + args + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The --out-dir of a run: a folder that does not exist yet (worldgen creates
// it), inside a fresh temporary directory removed at the end of the test.
fs::path out_dir(const obms_test::TempDir& tmp) { return tmp.dir() / "out"; }

std::vector<fs::path> files_under(const fs::path& root) {
  std::vector<fs::path> out;
  if (!fs::exists(root)) return out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), root));
  std::sort(out.begin(), out.end());
  return out;
}

worldgen::Params params(const std::string& family, std::uint64_t seed, int count) {
  worldgen::Params p = worldgen::defaults_for(family);
  p.seed = seed;
  p.count = count;
  return p;
}

double route_heading(const sim::World& w, std::size_t segment) {
  const sim::Vec2 d = w.route[segment + 1] - w.route[segment];
  return std::atan2(d.y, d.x);
}

// The corridor's width where the route starts: the nearest walls to the
// left and right of the first waypoint, perpendicular to the route.
double width_at_start(const sim::World& w) {
  const double h = route_heading(w, 0);
  double left = sim::kNoHit, right = sim::kNoHit;
  for (const auto& s : w.walls) {
    left = std::min(left, sim::ray_distance(w.route[0], sim::unit(h + sim::kPi / 2), s));
    right = std::min(right, sim::ray_distance(w.route[0], sim::unit(h - sim::kPi / 2), s));
  }
  return left + right;
}

// ---- the random stream and the geometry ----

TEST(WorldgenRng, IsTheStandardEngineWithAFixedMapping) {
  // std::mt19937_64's 10000th output is fixed by the C++ standard.
  std::mt19937_64 engine;
  engine.discard(9999);
  EXPECT_EQ(engine(), 9981545732273789042ULL);
  worldgen::Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.uniform01(), b.uniform01());
  worldgen::Rng r(7);
  for (int i = 0; i < 1000; ++i) {
    const double u = r.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const double q = r.quantized(1.3, 2.0, 0.01);
    ASSERT_GE(q, 1.3);
    ASSERT_LE(q, 2.0);
    ASSERT_EQ(q, std::round(q * 100.0) / 100.0);  // a whole number of cm, printed as such
    const int k = r.integer(1, 3);
    ASSERT_GE(k, 1);
    ASSERT_LE(k, 3);
  }
  // Worlds get independent streams: index, seed and family all matter.
  EXPECT_NE(worldgen::world_seed("corridor", 1, 0), worldgen::world_seed("corridor", 1, 1));
  EXPECT_NE(worldgen::world_seed("corridor", 1, 0), worldgen::world_seed("corridor", 2, 0));
  EXPECT_NE(worldgen::world_seed("corridor", 1, 0), worldgen::world_seed("sbend", 1, 0));
}

TEST(WorldgenPath, ArcAndOffsetsKeepTheirDistance) {
  // North 2 m, a right turn of 90 deg on 0.9 m, east 2 m: the end is at
  // (0.9 + 2, 2 + 0.9).
  worldgen::Path p({0, 0}, sim::kPi / 2);
  p.straight(2.0);
  p.arc(0.9, -sim::kPi / 2);
  p.straight(2.0);
  EXPECT_NEAR(p.end().x, 2.9, 1e-12);
  EXPECT_NEAR(p.end().y, 2.9, 1e-12);
  EXPECT_NEAR(p.length(), 4.0 + 0.9 * sim::kPi / 2, 1e-12);
  const auto route = p.sample(0.0, p.length(), 1.0, sim::deg_to_rad(10.0));
  // Walls 0.7 m either side: every route point is 0.7 m from the nearest
  // wall, or up to 8 mm farther where the outer arc's circumscribed
  // polygon (15 deg a side) bulges out: 0.9 (1 - cos 7.5 deg).
  for (double d : {0.7, -0.7}) {
    const auto wall = p.offset(d, sim::deg_to_rad(15.0));
    for (const auto& q : route) {
      double best = 1e9;
      for (std::size_t i = 0; i + 1 < wall.size(); ++i) best = std::min(best, sim::distance(q, sim::Segment{wall[i], wall[i + 1]}));
      EXPECT_GT(best, 0.7 - 0.001) << d;
      EXPECT_LT(best, 0.7 + 0.008) << d;
    }
  }
  // An arc tighter than the offset collapses to its centre on the inside.
  worldgen::Path q({0, 0}, 0.0);
  q.straight(1.0);
  q.arc(0.5, sim::kPi / 2);
  q.straight(1.0);
  const auto inner = q.offset(0.5, sim::deg_to_rad(15.0));
  ASSERT_EQ(inner.size(), 3u);
  EXPECT_NEAR(inner[1].x, 1.0, 1e-12);
  EXPECT_NEAR(inner[1].y, 0.5, 1e-12);
}

TEST(WorldgenPath, ChainGoesRoundAnObstacleAndBack) {
  // A pass circle of 1.1 m round (4, 0), turning circles of 0.9 m (just
  // touching it, and touching y = 0): the route leaves y = 0, goes over the
  // top clockwise, and comes back.
  const double r = 0.9, d = 1.1, dx = std::sqrt((r + d) * (r + d) - r * r);
  const std::vector<worldgen::Guide> g = {{{4 - dx, r}, r, 1}, {{4, 0}, d, -1}, {{4 + dx, r}, r, 1}};
  const auto chain = worldgen::chain_path(0.0, 0.0, g, 9.0, sim::deg_to_rad(200));
  ASSERT_TRUE(chain.path) << chain.reason;
  EXPECT_NEAR(chain.path->end().x, 9.0, 1e-9);
  double top = 0.0;
  for (const auto& q : chain.path->sample(0, chain.path->length(), 0.05, 0.01)) {
    EXPECT_GE(sim::norm(q - sim::Vec2{4, 0}), d - 1e-6);
    top = std::max(top, q.y);
  }
  EXPECT_NEAR(top, d, 1e-3);
  // Overlapping pass circles of opposite direction have no tangent.
  const std::vector<worldgen::Guide> bad = {{{1, r}, r, 1}, {{2, 0}, d, -1}, {{3, 0}, d, 1}, {{4, -r}, r, -1}};
  EXPECT_FALSE(worldgen::chain_path(0.0, 0.0, bad, 9.0, sim::deg_to_rad(200)).path);
}

// ---- determinism ----

TEST(Worldgen, SameSeedSameBytesOtherSeedOtherWorlds) {
  for (const auto& family : worldgen::kFamilies) {
    // b asks for fewer worlds than a: world i does not depend on --count.
    auto a = worldgen::generate(params(family, 5, 3));
    auto b = worldgen::generate(params(family, 5, 2));
    auto c = worldgen::generate(params(family, 6, 2));
    ASSERT_TRUE(a.ok()) << a.error().message;
    ASSERT_TRUE(b.ok() && c.ok());
    for (int i = 0; i < 2; ++i) {
      EXPECT_EQ(a->worlds[i].text, b->worlds[i].text) << family << " " << i;
      EXPECT_EQ(a->worlds[i].drawn, b->worlds[i].drawn) << family << " " << i;
      EXPECT_NE(a->worlds[i].text, c->worlds[i].text) << family << " " << i;
      EXPECT_NE(a->worlds[i].drawn, c->worlds[i].drawn) << family << " " << i;
    }
    EXPECT_NE(a->worlds[0].drawn, a->worlds[1].drawn) << family;
    auto again = worldgen::generate(params(family, 5, 3));
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again->manifest_text, a->manifest_text) << family;
    for (int i = 0; i < 3; ++i) EXPECT_EQ(again->worlds[i].text, a->worlds[i].text) << family << " " << i;
  }
}

TEST(Worldgen, ATurnedFamilyIsTheSameDrawsTurnedAboutTheOrigin) {
  for (const auto& family : worldgen::kFamilies) {
    SCOPED_TRACE(family);
    auto plain = worldgen::generate(params(family, 11, 2));
    worldgen::Params turned_params = params(family, 11, 2);
    turned_params.rotate_deg = 90.0;
    auto turned = worldgen::generate(turned_params);
    ASSERT_TRUE(plain.ok()) << plain.error().message;
    ASSERT_TRUE(turned.ok()) << turned.error().message;
    EXPECT_NE(turned->manifest_text.find("\"rotate_deg\": 90.0"), std::string::npos);
    EXPECT_EQ(plain->manifest_text.find("rotate_deg"), std::string::npos);  // unturned manifests as before
    for (int i = 0; i < 2; ++i) {
      const auto& a = plain->worlds[i];
      const auto& b = turned->worlds[i];
      EXPECT_EQ(b.name, a.name + "-r90");
      EXPECT_EQ(b.drawn, a.drawn);  // the same draw
      auto wa = sim::parse_world(a.text, a.name);
      auto wb = sim::parse_world(b.text, b.name);
      ASSERT_TRUE(wa.ok() && wb.ok());
      // Turned by +90 deg: (x, y) -> (-y, x), to the file's millimetre.
      auto turned_by_90 = [](sim::Vec2 p) { return sim::Vec2{-p.y, p.x}; };
      auto near = [](sim::Vec2 p, sim::Vec2 q) { return std::abs(p.x - q.x) < 2e-3 && std::abs(p.y - q.y) < 2e-3; };
      ASSERT_EQ(wb->walls.size(), wa->walls.size());
      for (std::size_t k = 0; k < wa->walls.size(); ++k) {
        EXPECT_TRUE(near(wb->walls[k].a, turned_by_90(wa->walls[k].a)) && near(wb->walls[k].b, turned_by_90(wa->walls[k].b)))
            << "wall " << k;
      }
      ASSERT_EQ(wb->circles.size(), wa->circles.size());
      for (std::size_t k = 0; k < wa->circles.size(); ++k) {
        EXPECT_TRUE(near(wb->circles[k].centre, turned_by_90(wa->circles[k].centre))) << "circle " << k;
        EXPECT_EQ(wb->circles[k].radius_m, wa->circles[k].radius_m);
      }
      ASSERT_EQ(wb->starts.size(), wa->starts.size());
      for (std::size_t k = 0; k < wa->starts.size(); ++k) {
        EXPECT_TRUE(near({wb->starts[k].x_m, wb->starts[k].y_m}, turned_by_90({wa->starts[k].x_m, wa->starts[k].y_m})));
        EXPECT_NEAR(std::remainder(wb->starts[k].heading_rad - wa->starts[k].heading_rad - std::numbers::pi / 2,
                                   2 * std::numbers::pi),
                    0.0, 1e-3)
            << "start " << k;
      }
      ASSERT_EQ(wb->route.size(), wa->route.size());
      for (std::size_t k = 0; k < wa->route.size(); ++k) EXPECT_TRUE(near(wb->route[k], turned_by_90(wa->route[k])));
      EXPECT_TRUE(near(wb->goal.centre, turned_by_90(wa->goal.centre)));
      // And it passed the same checks: the follower drives it as before.
      ASSERT_FALSE(b.report.runs.empty());
      EXPECT_NEAR(b.report.runs.front().min_clearance_m, a.report.runs.front().min_clearance_m, 0.02);
    }
  }
}

TEST(Worldgen, ATurnedWorldsNameSaysTheAngleExactly) {
  worldgen::Params p = params("corridor", 3, 1);
  p.rotate_deg = -22.5;
  EXPECT_EQ(worldgen::world_name(p, 0), "corridor-s3-i0-rm22.5");
  p.rotate_deg = 0.25;
  EXPECT_EQ(worldgen::world_name(p, 0), "corridor-s3-i0-r0.25");
  p.rotate_deg = 0.0;
  EXPECT_EQ(worldgen::world_name(p, 0), "corridor-s3-i0");
  // Turned the other way, the same draw: -90 deg is (x, y) -> (y, -x).
  worldgen::Params minus = params("corridor", 3, 1);
  minus.rotate_deg = -90.0;
  auto a = worldgen::generate(params("corridor", 3, 1));
  auto b = worldgen::generate(minus);
  ASSERT_TRUE(a.ok() && b.ok());
  auto wa = sim::parse_world(a->worlds[0].text, "a");
  auto wb = sim::parse_world(b->worlds[0].text, "b");
  ASSERT_TRUE(wa.ok() && wb.ok());
  EXPECT_NEAR(wb->goal.centre.x, wa->goal.centre.y, 2e-3);
  EXPECT_NEAR(wb->goal.centre.y, -wa->goal.centre.x, 2e-3);
}

TEST(WorldgenCli, SameCommandWritesByteIdenticalFiles) {
  const obms_test::TempDir tmp_one("worldgen-bytes1"), tmp_two("worldgen-bytes2");
  const fs::path one = out_dir(tmp_one), two = out_dir(tmp_two);
  for (const fs::path* d : {&one, &two}) {
    const CliRun r = run("--family sbend --seed 3 --count 3 --split 0.5 --quiet --out-dir " + d->string());
    ASSERT_EQ(r.status, 0) << r.out;
  }
  const auto files = files_under(one);
  ASSERT_EQ(files, files_under(two));
  ASSERT_EQ(files.size(), 4u);  // 3 worlds and the manifest
  for (const auto& f : files) EXPECT_EQ(slurp(one / f), slurp(two / f)) << f;
}

TEST(Worldgen, TheCommittedSetIsWhatTheGeneratorWrites) {
  // etc/worlds/families comes from scripts/make-families (seed 11, 8 per
  // family, split 0.5); world i does not depend on --count, so the first
  // two of each family are enough to catch a generator that drifted.
  const fs::path set = fs::path(OBMS_SOURCE_DIR) / "etc/worlds/families";
  for (const auto& family : worldgen::kFamilies) {
    auto g = worldgen::generate(params(family, 11, 2));
    ASSERT_TRUE(g.ok()) << g.error().message;
    for (const auto& w : g->worlds)
      EXPECT_EQ(slurp(set / family / "train" / (w.name + ".json")), w.text)
          << family << ": " << w.name << " differs; rerun scripts/make-families";
    const json m = json::parse(slurp(set / family / "manifest.json"));
    EXPECT_EQ(m["count"], 8);
    EXPECT_EQ(m["split"], 0.5);
    EXPECT_EQ(files_under(set / family).size(), 9u);  // 4 train, 4 test, the manifest
    // Every file the manifest lists loads with the one world reader.
    ASSERT_EQ(m["worlds"].size(), 8u);
    for (const auto& e : m["worlds"]) {
      auto w = sim::load_world((set / family / e["file"].get<std::string>()).string());
      EXPECT_TRUE(w.ok()) << w.error().message;
      EXPECT_EQ(e["split"], e["index"].get<int>() < 4 ? "train" : "test");
    }
  }
}

// ---- every world loads and is driven to its goal ----

class FamilyWorlds : public ::testing::TestWithParam<std::string> {};

TEST_P(FamilyWorlds, LoadAndTheFollowerCompletesThemFromEveryStart) {
  const obms_test::TempDir tmp("worldgen-drive-" + GetParam());
  const fs::path out = out_dir(tmp);
  const CliRun r = run("--family " + GetParam() + " --seed 11 --count 2 --quiet --out-dir " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const json manifest = json::parse(slurp(out / "manifest.json"));
  ASSERT_EQ(manifest["worlds"].size(), 2u);
  for (const auto& entry : manifest["worlds"]) {
    const std::string file = (out / entry["file"].get<std::string>()).string();
    auto w = sim::load_world(file);
    ASSERT_TRUE(w.ok()) << w.error().message;
    EXPECT_EQ(w->name, entry["name"].get<std::string>());
    EXPECT_EQ(w->laps, 1);
    EXPECT_GE(w->starts.size(), 4u);
    EXPECT_NEAR(w->goal.radius_m, 0.5, 1e-12);
    EXPECT_TRUE(w->in_goal(w->route.back()));
    // The first start on the route's start, along it; the others near it.
    EXPECT_NEAR(w->starts[0].x_m, w->route[0].x, 1e-9);
    EXPECT_NEAR(w->starts[0].y_m, w->route[0].y, 1e-9);
    EXPECT_NEAR(sim::wrap_rad(w->starts[0].heading_rad - route_heading(*w, 0)), 0.0, 1e-3);
    // Driven again here with other noise seeds than the generator used.
    const sim::BodySpec body;
    for (std::size_t start = 0; start < w->starts.size(); ++start) {
      auto s = sim::Simulation::create(*w, body, sim::SimOptions{}, 1000 + start);
      ASSERT_TRUE(s.ok());
      ASSERT_TRUE(s->place(w->starts[start]).ok());
      s->set_motor_power(true);
      sim::RouteFollower follower(*w);
      sim::RunProgress progress(*w);
      follower.reset(s->pose());
      progress.reset(s->pose());
      double min_clearance = 1e9;
      for (int tick = 0; tick < 20 * 120 && !progress.complete(); ++tick) {
        s->advance_to(common::from_seconds(tick / 20.0));
        const auto wheels = sim::wheel_speeds(follower.update(s->pose()), body.wheel_radius_m, body.wheel_base_m);
        s->set_wheel_setpoints(wheels[0], wheels[1]);
        progress.update({s->pose().x_m, s->pose().y_m});
        min_clearance = std::min(min_clearance, w->clearance({s->pose().x_m, s->pose().y_m}) - body.body_radius_m);
      }
      EXPECT_TRUE(progress.complete()) << file << " start " << start;
      EXPECT_EQ(s->collision_count(), 0u) << file << " start " << start;
      EXPECT_GT(min_clearance, 0.2) << file << " start " << start;
    }
    // The route keeps the clearance (0.4 m robot edge to obstacle) and its
    // turns and the follower's turns from starts[0] are 0.8 m or wider.
    EXPECT_GE(entry["check"]["route_clearance_m"].get<double>(), 0.395) << file;
    EXPECT_GE(entry["check"]["route_turn_radius_m"].get<double>(), 0.8) << file;
    EXPECT_GE(entry["check"]["driven_tightest_turn_m"].get<double>(), 0.8) << file;
  }
}

INSTANTIATE_TEST_SUITE_P(Families, FamilyWorlds, ::testing::Values("corridor", "sbend", "obstacles", "room", "slalom"));

// ---- drawn parameters stay in their ranges, on the geometry too ----

TEST(WorldgenRanges, CorridorWidthAndTurnFromTheWalls) {
  for (const std::string family : {"corridor", "sbend"}) {
    worldgen::Params p = params(family, 21, 4);
    p.width_m = {1.5, 1.7};
    p.turn_deg = family == "corridor" ? worldgen::Range{100, 120} : worldgen::Range{50, 60};
    auto g = worldgen::generate(p);
    ASSERT_TRUE(g.ok()) << g.error().message;
    for (const auto& gw : g->worlds) {
      auto w = sim::parse_world(gw.text, gw.file);
      ASSERT_TRUE(w.ok());
      const double width = gw.drawn["width_m"].get<double>();
      EXPECT_GE(width, 1.5);
      EXPECT_LE(width, 1.7);
      EXPECT_NEAR(width_at_start(*w), width, 0.002) << gw.name;  // walls at mm
      // Turns: the heading change along the route (CCW positive).
      double turned = 0.0, most = 0.0;
      for (std::size_t i = 1; i + 1 < w->route.size(); ++i) {
        turned += sim::wrap_rad(route_heading(*w, i) - route_heading(*w, i - 1));
        most = std::max(most, std::abs(turned));
      }
      if (family == "corridor") {
        const double turn = gw.drawn["turn_deg"].get<double>();
        EXPECT_GE(turn, 100.0);
        EXPECT_LE(turn, 120.0);
        const double side = gw.drawn["turn_side"] == "left" ? 1.0 : -1.0;
        EXPECT_NEAR(sim::rad_to_deg(turned), side * turn, 0.5) << gw.name;
      } else {
        const auto turns = gw.drawn["turns_deg"];
        for (const auto& t : turns) {
          EXPECT_GE(t.get<double>(), 50.0);
          EXPECT_LE(t.get<double>(), 60.0);
        }
        EXPECT_NE(gw.drawn["turn_sides"][0], gw.drawn["turn_sides"][1]);
        EXPECT_NEAR(sim::rad_to_deg(most), turns[0].get<double>(), 0.5) << gw.name;
        EXPECT_NEAR(sim::rad_to_deg(std::abs(turned)), std::abs(turns[0].get<double>() - turns[1].get<double>()), 0.5) << gw.name;
      }
    }
  }
}

TEST(WorldgenRanges, ObstaclesCountRadiusAndSide) {
  worldgen::Params p = params("obstacles", 4, 5);
  p.obstacles = {2, 3};
  p.radius_m = {0.35, 0.45};
  auto g = worldgen::generate(p);
  ASSERT_TRUE(g.ok()) << g.error().message;
  std::set<std::string> sides;
  for (const auto& gw : g->worlds) {
    auto w = sim::parse_world(gw.text, gw.file);
    ASSERT_TRUE(w.ok());
    const auto& obs = gw.drawn["obstacles"];
    ASSERT_EQ(w->circles.size(), obs.size());
    EXPECT_GE(w->circles.size(), 2u);
    EXPECT_LE(w->circles.size(), 3u);
    const double length = gw.drawn["room_length_m"].get<double>();
    EXPECT_GE(length, p.length_m.min);
    EXPECT_LE(length, p.length_m.max);
    EXPECT_NEAR(w->walls[0].b.x, length, 1e-9);  // the south wall runs the room's length
    for (std::size_t i = 0; i < obs.size(); ++i) {
      const sim::Circle& c = w->circles[i];
      EXPECT_GE(c.radius_m, 0.35);
      EXPECT_LE(c.radius_m, 0.45);
      // Off the centre line by 0.25 - 0.40 m, away from the pass side (the
      // geometry decides the side: the route takes the wider gap).
      const double off = c.centre.y - gw.drawn["room_width_m"].get<double>() / 2;
      EXPECT_GE(std::abs(off), 0.25 - 1e-9) << gw.name;
      EXPECT_LE(std::abs(off), 0.40 + 1e-9) << gw.name;
      EXPECT_EQ(obs[i]["side"] == "left" ? -1 : 1, off > 0 ? 1 : -1) << gw.name << " obstacle " << i;
      // The route passes the obstacle on the drawn side: where it is
      // level with the obstacle's centre it is above (left) or below it.
      const std::string side = obs[i]["side"];
      sides.insert(side);
      for (std::size_t k = 0; k + 1 < w->route.size(); ++k) {
        const sim::Vec2 a = w->route[k], b = w->route[k + 1];
        if ((a.x - c.centre.x) * (b.x - c.centre.x) > 0) continue;
        const double y = a.y + (b.y - a.y) * (c.centre.x - a.x) / (b.x - a.x);
        EXPECT_GT((side == "left" ? 1 : -1) * (y - c.centre.y), c.radius_m + 0.65 - 0.005) << gw.name << " obstacle " << i;
      }
    }
  }
  EXPECT_EQ(sides.size(), 2u);  // both sides drawn over these worlds
}

TEST(WorldgenRanges, RoomClutterAndLength) {
  worldgen::Params p = params("room", 9, 4);
  p.clutter = {3, 4};
  p.length_m = {8.0, 8.5};
  auto g = worldgen::generate(p);
  ASSERT_TRUE(g.ok()) << g.error().message;
  for (const auto& gw : g->worlds) {
    auto w = sim::parse_world(gw.text, gw.file);
    ASSERT_TRUE(w.ok());
    const std::size_t stubs = w->walls.size() - 4;
    EXPECT_GE(w->circles.size() + stubs, 3u) << gw.name;
    EXPECT_LE(w->circles.size() + stubs, 4u) << gw.name;
    EXPECT_EQ(gw.drawn["clutter"].size(), w->circles.size() + stubs);
    for (const auto& c : w->circles) {
      EXPECT_GE(c.radius_m, p.radius_m.min);
      EXPECT_LE(c.radius_m, p.radius_m.max);
    }
    EXPECT_GE(w->walls[0].b.x, 8.0);
    EXPECT_LE(w->walls[0].b.x, 8.5);
    // From one end to the other.
    EXPECT_NEAR(w->route.front().x, 0.8, 1e-9);
    EXPECT_NEAR(w->route.back().x, w->walls[0].b.x - 0.8, 0.002);
    for (const auto& t : gw.drawn["turns"]) {
      EXPECT_GE(t["turn_deg"].get<double>(), 15.0);
      EXPECT_LE(t["turn_deg"].get<double>(), 35.0);
    }
    // The route merges from an off-centre start onto the centre line, so
    // the side it turns to first is the side with more room (the geometry
    // decides it, not a coin flip): start at least 0.5 m off the middle,
    // goal on the middle, first turn towards it, second turn back.
    const double middle = gw.drawn["room_width_m"].get<double>() / 2.0;
    const double off = w->route.front().y - middle;
    EXPECT_GE(std::abs(off), 0.5 - 0.005) << gw.name;
    EXPECT_NEAR(std::abs(off), gw.drawn["merge_m"].get<double>(), 0.006) << gw.name;
    EXPECT_NEAR(w->route.back().y, middle, 0.006) << gw.name;
    EXPECT_NEAR(w->goal.centre.y, middle, 0.006) << gw.name;
    const auto& turns = gw.drawn["turns"];
    ASSERT_EQ(turns.size(), 2u) << gw.name;
    EXPECT_EQ(turns[0]["side"], off < 0 ? "left" : "right") << gw.name;
    EXPECT_NE(turns[0]["side"], turns[1]["side"]) << gw.name;
    EXPECT_EQ(gw.drawn["merge_side"], turns[0]["side"]) << gw.name;
  }
}

// ---- impossible parameters: a clear error, nothing written ----

TEST(WorldgenCli, ImpossibleParametersAreRefusedAndNothingIsWritten) {
  const obms_test::TempDir tmp("worldgen-refused");
  const fs::path dir = tmp.dir();
  const std::string out = " --out-dir " + dir.string() + "/out";
  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"--family corridor --width-min 1.8 --width-max 1.5", "--width-min 1.8 m is above --width-max 1.5 m: the range is empty"},
      {"--family corridor --width-min 0.9", "--width-min 0.9 m: the robot is 0.5 m across and needs a corridor at least 1.0 m wide"},
      {"--family sbend --width-min 1.2", "--width-min 1.2 m: a corridor narrower than 1.30 m leaves less than --clearance 0.4 m"},
      {"--family corridor --turn-max 180", "--turn-max 180 deg: a turn must be in (0, 180) deg"},
      {"--family sbend --turn-min 0", "--turn-min 0 deg: a turn must be in (0, 180) deg"},
      {"--family obstacles --obstacles-max 3 --length-max 9",
       "--obstacles-max 3: 3 obstacles of radius >= --radius-min 0.3 m need a room at least 9.41 m long"},
      {"--family obstacles --obstacles-min 3 --obstacles-max 2", "--obstacles-min 3 is above --obstacles-max 2"},
      {"--family obstacles --radius-max 1.2", "--radius-max 1.2 m: an obstacle larger than 0.95 m cannot be passed"},
      {"--family corridor --count 0", "--count 0: must be at least 1"},
      {"--family maze", "--family maze: unknown family (known: corridor, sbend, obstacles, room, slalom)"},
      {"--family room --width-min 1.5", "--width-min: not used by family room (only by corridor, sbend)"},
      {"--family room --split 1.5", "--split 1.5: must be a fraction in [0, 1]"},
      {"--family room --seed -3", "--seed -3: expected a whole number"},
      {"--family room --clearance 0.1", "--clearance 0.1 m: must be in [0.25, 1]"},
      {"--family obstacles --rotate-deg 400", "--rotate-deg 400: must be an angle in [-360, 360] deg"},
      {"--family obstacles --rotate-deg nan", "--rotate-deg nan: must be an angle in [-360, 360] deg"},
      {"--family obstacles --rotate-deg 0.001", "--rotate-deg 0.001: at most two decimals"},
  };
  for (const auto& c : cases) {
    const CliRun r = run(c.args + out);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.out;
    EXPECT_NE(r.out.find("worldgen: " + c.message), std::string::npos) << c.args << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir / "out")) << c.args;
  }
  // An out-dir that cannot be created (a file is in the way).
  fs::create_directories(dir);
  std::ofstream(dir / "file") << "x";
  const CliRun r = run("--family corridor --count 1 --quiet --out-dir " + dir.string() + "/file/sub");
  EXPECT_EQ(r.status, 4) << r.out;
  EXPECT_NE(r.out.find("--out-dir " + dir.string() + "/file/sub: cannot create the folder"), std::string::npos) << r.out;
  EXPECT_EQ(files_under(dir), std::vector<fs::path>{"file"});
}

TEST(WorldgenCli, AWorldThatNeverPassesWritesNothing) {
  const obms_test::TempDir tmp("worldgen-never");
  const fs::path out = out_dir(tmp);
  // Eight 0.8 m clutter circles never fit beside the route in a 5 m room:
  // every draw fails, and after the last nothing has been written.
  const CliRun r = run("--family room --count 2 --clutter-min 8 --clutter-max 8 --radius-min 0.8 --radius-max 0.8 "
                       "--length-min 5 --length-max 5 --attempts 3 --quiet --out-dir " + out.string());
  EXPECT_EQ(r.status, 3) << r.out;
  EXPECT_NE(r.out.find("worldgen: room-s1-i0: no draw passed the checks in 3 attempts (--attempts); the last: "),
            std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
}

// ---- the split ----

TEST(WorldgenCli, SplitWritesTheRightCountsAndTheManifest) {
  const obms_test::TempDir tmp("worldgen-split");
  const fs::path out = out_dir(tmp);
  const CliRun r = run("--family corridor --seed 2 --count 5 --split 0.5 --quiet --out-dir " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 5 corridor worlds"), std::string::npos) << r.out;
  // round(0.5 * 5) = 3 (halves round up): i0..i2 train, i3 and i4 test.
  const std::vector<fs::path> want = {"manifest.json", "test/corridor-s2-i3.json", "test/corridor-s2-i4.json",
                                      "train/corridor-s2-i0.json", "train/corridor-s2-i1.json", "train/corridor-s2-i2.json"};
  EXPECT_EQ(files_under(out), want);
  const json m = json::parse(slurp(out / "manifest.json"));
  EXPECT_EQ(m["family"], "corridor");
  EXPECT_EQ(m["seed"], 2);
  EXPECT_EQ(m["split"], 0.5);
  ASSERT_EQ(m["worlds"].size(), 5u);
  for (int i = 0; i < 5; ++i) {
    const auto& e = m["worlds"][i];
    EXPECT_EQ(e["index"], i);
    EXPECT_EQ(e["seed"], 2);
    EXPECT_EQ(e["family"], "corridor");
    EXPECT_EQ(e["split"], i < 3 ? "train" : "test");
    EXPECT_EQ(e["file"], std::string(i < 3 ? "train/" : "test/") + "corridor-s2-i" + std::to_string(i) + ".json");
    EXPECT_TRUE(e["drawn"].contains("width_m"));
    EXPECT_TRUE(e["drawn"].contains("turn_deg"));
    EXPECT_TRUE(e["drawn"].contains("turn_side"));
  }
  // The same split over an existing folder rewrites it unchanged, with no
  // temporary files left behind; split 0 puts everything in test/.
  const std::string before = slurp(out / "manifest.json");
  ASSERT_EQ(run("--family corridor --seed 2 --count 5 --split 0.5 --quiet --out-dir " + out.string()).status, 0);
  EXPECT_EQ(slurp(out / "manifest.json"), before);
  EXPECT_EQ(files_under(out), want);
  const obms_test::TempDir tmp_none("worldgen-split0");
  const fs::path none = out_dir(tmp_none);
  ASSERT_EQ(run("--family room --count 2 --split 0 --quiet --out-dir " + none.string()).status, 0);
  EXPECT_EQ(files_under(none),
            (std::vector<fs::path>{"manifest.json", "test/room-s1-i0.json", "test/room-s1-i1.json"}));
  EXPECT_TRUE(fs::is_directory(none / "train"));
}

}  // namespace

// Issue 28: the slalom passes its obstacles on alternating sides, so the
// same view (an obstacle ahead, met from the side the last one was passed
// on) needs the other turn each time; it has at least two obstacles.
TEST(WorldgenSlalom, ObstaclesArePassedOnAlternatingSides) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    auto g = worldgen::generate(params("slalom", seed, 4));
    ASSERT_TRUE(g.ok()) << g.error().message;
    for (const auto& w : g->worlds) {
      const auto& list = w.drawn["obstacles"];
      ASSERT_GE(list.size(), 2u);
      for (std::size_t i = 1; i < list.size(); ++i) {
        EXPECT_NE(list[i]["side"].get<std::string>(), list[i - 1]["side"].get<std::string>()) << seed << " " << i;
      }
    }
  }
  worldgen::Params one = worldgen::defaults_for("slalom");
  one.obstacles = {1, 2};
  EXPECT_FALSE(worldgen::validate(one).ok());
}
