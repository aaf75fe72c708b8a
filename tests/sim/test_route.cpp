// The route follower and run judge on the shipped worlds: from every start,
// a pure-pursuit operator at 0.35 m/s with sensor noise on completes the run
// without touching anything. This is what the experiments rely on.

#include <string>

#include <gtest/gtest.h>

#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim_fixtures.hpp"

namespace {

using simtest::kWorlds;

class RouteRun : public ::testing::TestWithParam<const char*> {};

TEST_P(RouteRun, EveryStartReachesTheGoalWithoutCollision) {
  auto world = sim::load_world(kWorlds + GetParam() + ".json");
  ASSERT_TRUE(world.ok()) << world.error().message;
  const sim::BodySpec body;
  for (std::size_t start = 0; start < world->starts.size(); ++start) {
    auto s = sim::Simulation::create(*world, body, sim::SimOptions{}, 11 + start);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE(s->place(world->starts[start]).ok());
    s->set_motor_power(true);
    sim::RouteFollower follower(*world);
    sim::RunProgress progress(*world);
    follower.reset(s->pose());
    progress.reset(s->pose());
    double min_clearance = 1e9;
    int tick = 0;
    for (; tick < 20 * 120 && !progress.complete(); ++tick) {  // 20 Hz, 2 minutes at most
      s->advance_to(common::from_seconds(tick / 20.0));
      const auto wheels = sim::wheel_speeds(follower.update(s->pose()), body.wheel_radius_m, body.wheel_base_m);
      s->set_wheel_setpoints(wheels[0], wheels[1]);
      progress.update({s->pose().x_m, s->pose().y_m});
      min_clearance = std::min(min_clearance, s->world().clearance({s->pose().x_m, s->pose().y_m}) - body.body_radius_m);
    }
    EXPECT_TRUE(progress.complete()) << GetParam() << " start " << start << ": passed " << progress.passed() << "/"
                                     << progress.required();
    EXPECT_EQ(s->collision_count(), 0u) << GetParam() << " start " << start;
    EXPECT_GT(min_clearance, 0.2) << GetParam() << " start " << start;
  }
}

INSTANTIATE_TEST_SUITE_P(Worlds, RouteRun, ::testing::Values("corridor", "obstacle", "figure8", "figure8-open"));

TEST(RunProgress, NeedsTheWaypointsInOrderThenTheGoal) {
  sim::World w;
  w.name = "line";
  w.starts = {{0, 0, 0}};
  w.route = {{0, 0}, {2, 0}, {4, 0}};
  w.goal = {{4, 0}, 0.3};
  sim::RunProgress p(w, 0.5);
  p.reset({0, 0, 0});
  EXPECT_EQ(p.required(), 3u);
  EXPECT_FALSE(p.update({0, 0}));
  EXPECT_FALSE(p.update({4, 0}));  // skipped (2, 0): not complete
  EXPECT_EQ(p.passed(), 1u);
  EXPECT_FALSE(p.update({2, 0.2}));
  EXPECT_TRUE(p.update({3.9, 0.1}));
}

TEST(RunProgress, LapsWrapAroundAClosedRoute) {
  sim::World w;
  w.name = "loop";
  w.starts = {{0, 0, 0}};
  w.route = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  w.goal = {{0, 0}, 0.3};
  w.laps = 2;
  sim::RunProgress p(w, 0.5);
  p.reset({0, 0, 0});
  EXPECT_EQ(p.required(), 8u);
  const sim::Vec2 lap[] = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  for (const auto& q : lap) EXPECT_FALSE(p.update(q));
  for (const auto& q : lap) p.update(q);
  EXPECT_EQ(p.passed(), 8u);
  EXPECT_FALSE(p.complete());  // (0, 2) is not in the goal
  EXPECT_TRUE(p.update({0.1, 0.1}));
}

TEST(WheelSpeeds, FromATwist) {
  // v = 0.4 m/s, w = 0.4 rad/s, r = 0.08, b = 0.4: (0.4 -+ 0.08) / 0.08 = 4, 6 rad/s.
  const auto w = sim::wheel_speeds({0.4, 0.4}, 0.08, 0.4);
  EXPECT_NEAR(w[0], 4.0, 1e-12);
  EXPECT_NEAR(w[1], 6.0, 1e-12);
}

}  // namespace
