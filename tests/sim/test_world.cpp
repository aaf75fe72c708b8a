// World files: the shipped worlds load and are drivable; each kind of
// malformed file is rejected with a message naming the file and the field.

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "sim/simulation.hpp"
#include "sim/world.hpp"
#include "sim_fixtures.hpp"

namespace {

using simtest::kWorlds;

// A valid world; tests break one thing at a time.
std::string valid_with(const std::string& replace_key = "", const std::string& with = "") {
  std::string walls = R"("walls": [[0,0,4,0],[4,0,4,4],[4,4,0,4],[0,4,0,0]])";
  std::string circles = R"("circles": [[2,2,0.3]])";
  std::string starts = R"("starts": [[1,1,0],[1,3,-90]])";
  std::string route = R"("route": [[1,1],[3,1],[3,3]])";
  std::string goal = R"("goal": [3,3,0.4])";
  std::string laps = R"("laps": 1)";
  std::string name = R"("name": "box")";
  auto pick = [&](const char* key, const std::string& dflt) {
    return replace_key == key ? with : dflt;
  };
  std::string out = "{" + pick("name", name);
  for (auto [k, v] : {std::pair{"walls", walls}, {"circles", circles}, {"starts", starts}, {"route", route},
                      {"goal", goal}, {"laps", laps}}) {
    const std::string item = pick(k, v);
    if (!item.empty()) out += ", " + item;
  }
  return out + "}";
}

std::string error_of(const std::string& text) {
  auto w = sim::parse_world(text, "x.json");
  EXPECT_FALSE(w.ok()) << "accepted: " << text;
  if (w.ok()) return "";
  EXPECT_EQ(w.error().code, "bad_world");
  return w.error().message;
}

TEST(WorldParse, ValidWorldParses) {
  auto w = sim::parse_world(valid_with(), "x.json");
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->name, "box");
  EXPECT_EQ(w->walls.size(), 4u);
  ASSERT_EQ(w->circles.size(), 1u);
  EXPECT_DOUBLE_EQ(w->circles[0].radius_m, 0.3);
  ASSERT_EQ(w->starts.size(), 2u);
  EXPECT_NEAR(w->starts[1].heading_rad, -M_PI / 2, 1e-12);  // degrees in the file, radians in memory
  EXPECT_EQ(w->route.size(), 3u);
  EXPECT_DOUBLE_EQ(w->goal.radius_m, 0.4);
  EXPECT_EQ(w->laps, 1);
}

TEST(WorldParse, OptionalKeysDefault) {
  auto w = sim::parse_world(valid_with("circles", ""), "x.json");
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_TRUE(w->circles.empty());
  auto l = sim::parse_world(valid_with("laps", ""), "x.json");
  ASSERT_TRUE(l.ok());
  EXPECT_EQ(l->laps, 1);
}

TEST(WorldParse, WrongArityNamesTheEntry) {
  const std::string text = valid_with("walls", R"("walls": [[0,0,4,0],[4,0,4,4],[4,4,0,4],[0,4,0]])");
  EXPECT_EQ(error_of(text), "x.json: walls[3]: expected 4 numbers [x1,y1,x2,y2], got 3");
}

TEST(WorldParse, MissingRequiredField) {
  EXPECT_EQ(error_of(valid_with("walls", "")), "x.json: walls: missing (required)");
  EXPECT_EQ(error_of(valid_with("goal", "")), "x.json: goal: missing (required)");
  EXPECT_EQ(error_of(valid_with("name", R"("nom": "box")")).substr(0, 20), "x.json: nom: unknown");
}

TEST(WorldParse, WrongType) {
  EXPECT_EQ(error_of(valid_with("name", R"("name": 3)")), "x.json: name: expected a string, got a number");
  EXPECT_EQ(error_of(valid_with("starts", R"("starts": {"x": 1})")), "x.json: starts: expected a list, got an object");
  EXPECT_EQ(error_of(valid_with("route", R"("route": [[1,1],[3,"1"]])")),
            "x.json: route[1][1]: expected a number, got a string");
  EXPECT_EQ(error_of(valid_with("laps", R"("laps": 1.5)")), "x.json: laps: expected an integer >= 1, got a number");
}

TEST(WorldParse, NegativeRadius) {
  EXPECT_EQ(error_of(valid_with("circles", R"("circles": [[2,2,-0.3]])")),
            "x.json: circles[0]: radius must be > 0, got -0.3");
  EXPECT_EQ(error_of(valid_with("goal", R"("goal": [3,3,0])")), "x.json: goal: radius must be > 0, got 0");
}

TEST(WorldParse, UnknownKeyIsALikelyTypo) {
  const std::string msg = error_of(valid_with("laps", R"("lapz": 2)"));
  EXPECT_EQ(msg, "x.json: lapz: unknown key (known: name, walls, circles, starts, route, goal, laps, friction, floors, magnetic_zones)");
}

TEST(WorldParse, NonFiniteNumber) {
  // JSON has no NaN or infinity; a literal too large for a double is
  // rejected by the JSON reader itself (the message quotes the literal).
  const std::string msg = error_of(valid_with("route", R"("route": [[1,1],[1e999,1]])"));
  EXPECT_EQ(msg.rfind("x.json: number out of range", 0), 0u) << msg;
  EXPECT_NE(msg.find("1e999"), std::string::npos) << msg;
}

TEST(WorldParse, HugeFiniteNumbersAreOutOfRange) {
  // Found by tools/fuzz_world: a heading of 1.7e308 degrees became an
  // infinite heading in radians, and a wall reaching +-1e308 made every
  // distance to it NaN, so a start lying on it passed the body check.
  std::string msg = error_of(valid_with("starts", R"("starts": [[1,1,1.7e308]])"));
  EXPECT_EQ(msg, "x.json: starts[0][2]: out of range: |value| must be <= 1e6, got 1.7e+308");
  msg = error_of(valid_with("walls", R"("walls": [[-1e308,1,1e308,1]])"));
  EXPECT_EQ(msg, "x.json: walls[0][0]: out of range: |value| must be <= 1e6, got -1e+308");
  // The bound itself is accepted.
  EXPECT_TRUE(sim::parse_world(valid_with("walls", R"("walls": [[0,0,1e6,0]])"), "x.json").ok());
}

TEST(WorldParse, StartInsideAnObstacle) {
  // (2, 2.4) is 0.1 m from the edge of the 0.3 m disc at (2, 2): a 0.25 m body overlaps it.
  const std::string msg = error_of(valid_with("starts", R"("starts": [[1,1,0],[2,2.4,0]])"));
  EXPECT_EQ(msg.substr(0, 46), "x.json: starts[1]: a robot of radius 0.25 m at");
  // Too close to a wall as well.
  EXPECT_NE(error_of(valid_with("starts", R"("starts": [[0.1,1,0]])")).find("starts[0]: a robot"), std::string::npos);
}

TEST(WorldParse, RouteWaypointInsideAnObstacle) {
  EXPECT_NE(error_of(valid_with("route", R"("route": [[1,1],[2,2]])")).find("x.json: route[1]: a robot"),
            std::string::npos);
}

TEST(WorldParse, TooFewEntries) {
  EXPECT_EQ(error_of(valid_with("route", R"("route": [[1,1]])")), "x.json: route: expected at least 2 entries, got 1");
  EXPECT_EQ(error_of(valid_with("starts", R"("starts": [])")), "x.json: starts: expected at least 1 entries, got 0");
}

TEST(WorldParse, ZeroLengthWallAndBadLaps) {
  EXPECT_EQ(error_of(valid_with("walls", R"("walls": [[1,1,1,1]])")), "x.json: walls[0]: wall has zero length");
  EXPECT_EQ(error_of(valid_with("laps", R"("laps": 0)")), "x.json: laps: expected an integer in 1..1000, got 0");
}

TEST(WorldParse, NotJsonOrNotAnObject) {
  EXPECT_EQ(error_of("{\"name\": ").substr(0, 26), "x.json: not valid JSON (by");
  EXPECT_EQ(error_of("[1,2]"), "x.json: (top level): expected an object, got a list");
}

TEST(WorldLoad, MissingFileIsAnIoError) {
  auto w = sim::load_world(kWorlds + "does-not-exist.json");
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.error().code, "io");
  EXPECT_NE(w.error().message.find("does-not-exist.json: cannot open"), std::string::npos);
}

// The shipped worlds: every start and the whole route leave room for the
// 0.5 m robot with margin to spare, so sonar-only control has room to work.
class ShippedWorld : public ::testing::TestWithParam<const char*> {};

TEST_P(ShippedWorld, LoadsWithStartsRouteAndGoalClearOfObstacles) {
  auto w = sim::load_world(kWorlds + GetParam() + ".json");
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(w->name, GetParam());
  EXPECT_GE(w->starts.size(), 3u);
  constexpr double body = 0.25;
  constexpr double margin = 0.40;  // free space around the body along the route (README: >= 0.4 m)
  for (const auto& s : w->starts) EXPECT_GT(w->clearance({s.x_m, s.y_m}), body + 0.2) << s.x_m << "," << s.y_m;
  // Every centimetre of the route.
  double worst = 1e9;
  for (std::size_t i = 0; i + 1 < w->route.size(); ++i) {
    const sim::Vec2 a = w->route[i];
    const sim::Vec2 b = w->route[i + 1];
    const int n = static_cast<int>(std::ceil(sim::norm(b - a) / 0.01));
    for (int k = 0; k <= n; ++k) worst = std::min(worst, w->clearance(a + (static_cast<double>(k) / n) * (b - a)));
  }
  EXPECT_GT(worst, body + margin) << "route passes within " << worst << " m of an obstacle";
  EXPECT_GT(w->clearance(w->goal.centre), body + margin);
  // The route ends in the goal.
  EXPECT_TRUE(w->in_goal(w->route.back()));
}

INSTANTIATE_TEST_SUITE_P(Worlds, ShippedWorld, ::testing::Values("corridor", "obstacle", "figure8", "figure8-open"));

TEST(ShippedWorlds, Figure8RouteCrossesItselfAtTheMiddle) {
  auto w = sim::load_world(kWorlds + "figure8.json");
  ASSERT_TRUE(w.ok());
  // The route passes through its start point (the crossing) in the middle too.
  const sim::Vec2 centre = w->route.front();
  int visits = 0;
  for (const auto& p : w->route)
    if (sim::norm(p - centre) < 1e-9) ++visits;
  EXPECT_EQ(visits, 3);  // start, the crossing half-way, the end
  EXPECT_EQ(w->circles.size(), 2u);
}

// figure8-open exists for its perceptual aliasing (etc/worlds/README.md):
// from anywhere on the route the walls are out of the sonars' range, and at
// the crossing so are both obstacles, so the only thing a sonar can see is
// the obstacle being circled.
TEST(ShippedWorlds, Figure8OpenKeepsEverythingButTheCircledObstacleOutOfSonarRange) {
  auto w = sim::load_world(kWorlds + "figure8-open.json");
  ASSERT_TRUE(w.ok()) << w.error().message;
  const double range = sim::SonarSpec{}.max_range_m;  // the shipped robot's sonars
  ASSERT_EQ(w->circles.size(), 2u);
  for (std::size_t i = 0; i + 1 < w->route.size(); ++i) {
    const sim::Vec2 a = w->route[i];
    const sim::Vec2 b = w->route[i + 1];
    for (int k = 0; k <= 20; ++k) {
      const sim::Vec2 p = a + (k / 20.0) * (b - a);
      for (const auto& wall : w->walls) EXPECT_GT(sim::distance(p, wall), range) << p.x << "," << p.y;
    }
  }
  const sim::Vec2 crossing = w->route.front();
  for (const auto& c : w->circles) EXPECT_GT(sim::distance(crossing, c), range);
}

}  // namespace
