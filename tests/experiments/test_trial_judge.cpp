// TrialJudge on synthetic paths: success, progress, collision, timeout,
// stuck, the off-route rule and loops.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/world.hpp"
#include "tools/experiment/experiment.hpp"
#include "tools/experiment/trial_judge.hpp"

namespace experiment {
namespace {

using sim::kPi;  // a using-declaration, not a definition: the files share a unity batch

// A 4 m route east along y = 0, the goal circle (r = 0.4) at its end.
const RouteTrack kRoute({{0, 0}, {4, 0}}, 1);
const sim::Goal kGoal{{4, 0}, 0.4};

JudgeOptions options(double limit_s = 60.0) {
  JudgeOptions o;
  o.time_limit_s = limit_s;
  return o;
}

TEST(TrialJudge, DrivingTheRouteSucceedsInTheGoal) {
  TrialJudge j(kRoute, kGoal, options());
  j.reset({0, 0, 0}, 10.0);
  Verdict v;
  // 0.1 m per tick of 0.25 s: the finish (within 0.25 m) is at x = 3.75.
  for (int i = 1; i <= 40 && !v.done; ++i) v = j.update(10.0 + 0.25 * i, {0.1 * i, 0.05, 0}, false);
  EXPECT_TRUE(v.done);
  EXPECT_TRUE(v.success);
  EXPECT_FALSE(v.collision);
  EXPECT_EQ(v.reason, "goal");
  EXPECT_DOUBLE_EQ(v.progress, 1.0);
  EXPECT_NEAR(v.time_s, 0.25 * 38, 1e-9);  // x = 3.8 is the first tick at or past 3.75
}

TEST(TrialJudge, ProgressIsTheFractionCoveredAndCollisionEndsTheRun) {
  TrialJudge j(kRoute, kGoal, options());
  j.reset({0, 0, 0}, 0.0);
  (void)j.update(1.0, {1.0, 0.0, 0}, false);
  EXPECT_NEAR(j.verdict().progress, 0.25, 1e-12);
  EXPECT_FALSE(j.verdict().done);
  const Verdict v = j.update(2.0, {1.5, 0.0, 0}, true);
  EXPECT_TRUE(v.done);
  EXPECT_TRUE(v.collision);
  EXPECT_FALSE(v.success);
  EXPECT_EQ(v.reason, "collision");
  EXPECT_NEAR(v.progress, 0.375, 1e-12);
  // Frozen once done.
  EXPECT_NEAR(j.update(3.0, {3.9, 0.0, 0}, false).progress, 0.375, 1e-12);
}

TEST(TrialJudge, FarFromTheRouteMakesNoProgress) {
  TrialJudge j(kRoute, kGoal, options());
  j.reset({0, 0, 0}, 0.0);
  (void)j.update(1.0, {1.0, 0.0, 0}, false);
  (void)j.update(2.0, {2.0, 1.5, 0}, false);  // 1.5 m beside the route: ignored
  EXPECT_NEAR(j.verdict().progress, 0.25, 1e-12);
}

TEST(TrialJudge, InTheGoalCircleWithoutTheRouteIsNotSuccess) {
  // The finish needs the route covered: a start next to the goal that has
  // not driven the route does not succeed at once.
  TrialJudge j(kRoute, kGoal, options());
  j.reset({0, 0, 0}, 0.0);
  const Verdict v = j.update(0.1, {3.0, 0.6, 0}, false);  // progress 0.75, outside the goal
  EXPECT_FALSE(v.done);
  EXPECT_NEAR(v.progress, 0.0, 1e-12);  // 3 m ahead is beyond the search window
}

TEST(TrialJudge, TimeoutAndStuck) {
  TrialJudge t(kRoute, kGoal, options(5.0));
  t.reset({0, 0, 0}, 0.0);
  Verdict v;
  for (int i = 1; i <= 100 && !v.done; ++i) v = t.update(0.1 * i, {0.01 * i, 0.0, 0}, false);  // slow
  EXPECT_EQ(v.reason, "timeout");
  EXPECT_FALSE(v.success);
  EXPECT_NEAR(v.time_s, 5.0, 1e-9);

  JudgeOptions o = options(100.0);
  o.stuck_s = 3.0;
  TrialJudge s(kRoute, kGoal, o);
  s.reset({0, 0, 0}, 0.0);
  v = Verdict{};
  for (int i = 1; i <= 100 && !v.done; ++i) v = s.update(0.1 * i, {0.5, 0.0, 0.1 * i}, false);  // spins in place
  EXPECT_EQ(v.reason, "stuck");
  EXPECT_NEAR(v.time_s, 3.1, 1e-9);  // the last gain was the first tick, at t = 0.1
}

TEST(TrialJudge, LoopNeedsAWholeLapFromWhereItStarted) {
  // Square loop of 4 m, one lap; start at (1, 0.5) heading north (s = 1.5).
  const RouteTrack loop({{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}}, 1);
  TrialJudge j(loop, sim::Goal{{0, 0}, 0.3}, options());
  j.reset({1.0, 0.5, kPi / 2}, 0.0);
  EXPECT_NEAR(j.start_s_m(), 1.5, 1e-9);
  EXPECT_NEAR(j.finish_s_m(), 5.5, 1e-9);
  Verdict v;
  double t = 0.0;
  for (double s = 1.5; s <= 5.5 && !v.done; s += 0.05) {
    const sim::Vec2 p = loop.point_at(s);
    v = j.update(t += 0.1, {p.x, p.y, 0}, false);
  }
  EXPECT_TRUE(v.success);
  EXPECT_EQ(v.reason, "laps");
}

// Issue 28: with require_stop, driving through the goal is not success;
// stopping in it is, and the verdict says how far from its centre.
TEST(TrialJudge, RequireStopDrivingThroughTheGoalIsNotSuccessStoppingInItIs) {
  JudgeOptions o = options(60.0);
  o.require_stop = true;
  {
    TrialJudge j(kRoute, kGoal, o);
    j.reset({0, 0, 0}, 0.0);
    Verdict v;
    // 0.1 m per 0.25 s through the goal and on to x = 6.
    for (int i = 1; i <= 60; ++i) v = j.update(0.25 * i, {0.1 * i, 0.0, 0}, false);
    EXPECT_FALSE(v.success);
    EXPECT_NEAR(v.goal_distance_m, 2.0, 1e-9);
    // ... and then it comes to rest out there: over, not a success.
    for (int i = 61; i <= 70 && !v.done; ++i) v = j.update(0.25 * i, {6.0, 0.0, 0}, false);
    EXPECT_TRUE(v.done);
    EXPECT_FALSE(v.success);
    EXPECT_EQ(v.reason, "stopped_outside");
  }
  {
    TrialJudge j(kRoute, kGoal, o);
    j.reset({0, 0, 0}, 0.0);
    Verdict v;
    // Drives to x = 3.7 (inside the circle, 0.3 short of its centre) and stays.
    for (int i = 1; i <= 37; ++i) v = j.update(0.25 * i, {0.1 * i, 0.0, 0}, false);
    EXPECT_FALSE(v.done);  // in the goal but still moving: not yet
    int still_ticks = 0;
    for (int i = 38; i <= 60 && !v.done; ++i, ++still_ticks) v = j.update(0.25 * i, {3.7, 0.0, 0}, false);
    EXPECT_TRUE(v.done);
    EXPECT_TRUE(v.success);
    EXPECT_EQ(v.reason, "goal");
    EXPECT_NEAR(v.goal_distance_m, 0.3, 1e-9);
    EXPECT_EQ(still_ticks, 4);  // still for stop_s = 1 s of 0.25 s ticks
  }
  {
    // Without require_stop the same drive through succeeds on entering.
    TrialJudge j(kRoute, kGoal, options(60.0));
    j.reset({0, 0, 0}, 0.0);
    Verdict v;
    for (int i = 1; i <= 60 && !v.done; ++i) v = j.update(0.25 * i, {0.1 * i, 0.0, 0}, false);
    EXPECT_TRUE(v.success);
  }
}

TEST(TrialJudge, DefaultTimeLimitIsTwiceTheDrivingTimePlusTen) {
  EXPECT_DOUBLE_EQ(TrialJudge::default_time_limit_s(9.0, 0.3), 70.0);
}

TEST(PerturbedStarts, SeededWithinTheJitterClearOfObstaclesAndNotADemoStart) {
  auto w = sim::parse_world(R"({"name":"box","walls":[[0,0,4,0],[4,0,4,2],[4,2,0,2],[0,2,0,0]],
    "circles":[[2,1,0.3]],"starts":[[0.6,1,0],[3.4,1,180]],"route":[[0.6,1],[3.4,1]],"goal":[3.4,1,0.3]})",
                            "box");
  ASSERT_TRUE(w) << w.error().message;
  const auto a = perturbed_starts(*w, 20, 0.15, 10.0, 7, w->starts);
  const auto b = perturbed_starts(*w, 20, 0.15, 10.0, 7, w->starts);
  const auto c = perturbed_starts(*w, 20, 0.15, 10.0, 8, w->starts);
  ASSERT_EQ(a.size(), 20u);
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const sim::Pose& base = w->starts[i % 2];
    EXPECT_EQ(a[i].x_m, b[i].x_m);
    EXPECT_EQ(a[i].heading_rad, b[i].heading_rad);
    EXPECT_LE(std::abs(a[i].x_m - base.x_m), 0.15);
    EXPECT_LE(std::abs(a[i].y_m - base.y_m), 0.15);
    EXPECT_LE(std::abs(wrap_pi(a[i].heading_rad - base.heading_rad)), 10.0 * kPi / 180.0 + 1e-12);
    EXPECT_FALSE(w->overlaps({a[i].x_m, a[i].y_m}, 0.25));
    EXPECT_FALSE(a[i].x_m == base.x_m && a[i].y_m == base.y_m);
    differs = differs || a[i].x_m != c[i].x_m;
  }
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace experiment
