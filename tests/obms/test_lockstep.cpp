// Lock-step over the real TCP server: the loop waits for the client's step,
// runs faster than real time, and the same seed gives the same trace.
#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

struct TraceRow {
  std::uint64_t tick;
  double x, y, heading;
  std::vector<double> sonar;
  bool operator==(const TraceRow&) const = default;
};

// Teleop with learning for `ticks` ticks along a scripted command, then
// autonomous for as many; records the ground truth at every tick.
std::vector<TraceRow> run_once(std::uint64_t seed, int ticks, std::size_t* units_out) {
  RunningDaemon d(testing::sim_lockstep_config(seed));
  auto c = d.connect(proto::Role::control, "runner");
  EXPECT_TRUE(c) << c.error().message;
  auto& cl = **c;
  EXPECT_EQ(cl.welcome().clock, "lockstep");
  EXPECT_TRUE(cl.welcome().simulated);
  EXPECT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  EXPECT_TRUE(cl.request("sim_noise", {{"scale", 1.0}}));
  EXPECT_TRUE(cl.request("sim_reseed", {{"seed", seed}}));
  EXPECT_TRUE(cl.set_learning(true));
  EXPECT_TRUE(cl.set_mode("teleop"));
  auto ls = cl.request("lockstep", {{"enable", true}});
  EXPECT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  std::vector<TraceRow> trace;
  EXPECT_TRUE(cl.drive(0.0, 0.0));
  EXPECT_TRUE(cl.step(tick));
  for (int i = 0; i < 2 * ticks; ++i) {
    auto t = cl.telemetry_after(tick, 5s);
    EXPECT_TRUE(t) << "no telemetry after tick " << tick;
    if (!t) break;
    EXPECT_EQ(t->tick, tick + 1);  // exactly one tick per step
    tick = t->tick;
    EXPECT_TRUE(t->truth);
    trace.push_back({t->tick, t->truth->x_m, t->truth->y_m, t->truth->heading_deg, t->sonar_m});
    if (i == ticks) {
      EXPECT_TRUE(cl.set_mode("autonomous"));
    }
    if (i < ticks) {
      // Forward, turning with the nearest side sonar (a scripted operator).
      const double turn = t->sonar_m.front() - t->sonar_m.back();
      EXPECT_TRUE(cl.drive(2.0 - turn, 2.0 + turn));
    }
    EXPECT_TRUE(cl.step(tick));
  }
  auto st = cl.request("status");
  EXPECT_TRUE(st);
  *units_out = (*st)["units"].get<std::size_t>();
  return trace;
}

TEST(Lockstep, SameSeedSameTraceAndTheRobotMoves) {
  std::size_t units_a = 0;
  std::size_t units_b = 0;
  const auto a = run_once(42, 60, &units_a);
  const auto b = run_once(42, 60, &units_b);
  ASSERT_EQ(a.size(), 120u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(units_a, units_b);
  EXPECT_GT(units_a, 0u);
  // 60 ticks at up to 2 rad/s * 0.08 m: the robot has moved.
  EXPECT_GT(std::hypot(a[59].x - a[0].x, a[59].y - a[0].y), 0.1);
  // Simulated time advanced one period per tick.
  EXPECT_EQ(a.back().tick - a.front().tick, 119u);
}

TEST(Lockstep, LoopWaitsForTheClientsStep) {
  RunningDaemon d(testing::sim_lockstep_config(1));
  auto c = d.connect(proto::Role::control, "runner");
  ASSERT_TRUE(c) << c.error().message;
  auto ls = (*c)->request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  const std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  // No step: no new tick, however long we wait (ping is served meanwhile).
  EXPECT_TRUE((*c)->ping());
  auto st = (*c)->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["tick"].get<std::uint64_t>(), tick);
  EXPECT_EQ((*c)->request("step", {{"tick", tick + 5}}).error().code, "bad_tick");
  ASSERT_TRUE((*c)->step(tick));
  auto t = (*c)->telemetry_after(tick, 5s);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->tick, tick + 1);
  EXPECT_TRUE(t->lockstep);
}

TEST(Lockstep, RefusedOnTheRealClock) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::control, "runner");
  ASSERT_TRUE(c);
  EXPECT_EQ((*c)->request("lockstep", {{"enable", true}}).error().code, "not_lockstep");
  EXPECT_EQ((*c)->request("sim_place", {{"x", 0}, {"y", 0}, {"heading_deg", 0}}).error().code, "not_simulated");
}

TEST(Lockstep, SimPlaceLiftsACollidedRobotSoResetSucceeds) {
  RunningDaemon d(testing::sim_lockstep_config(3));
  auto c = d.connect(proto::Role::control, "runner");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  // Facing the corridor's left wall (x = 0) from 0.35 m: the body edge is 0.1 m away.
  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.35}, {"y", 1.5}, {"heading_deg", 180.0}}));
  ASSERT_TRUE(cl.set_mode("teleop"));
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(cl.step(tick));
  bool hit = false;
  for (int i = 0; i < 100 && !hit; ++i) {
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t);
    tick = t->tick;
    hit = t->estop && t->mode == "estop";
    if (!hit) {
      ASSERT_TRUE(cl.drive(3.0, 3.0));
    }
    ASSERT_TRUE(cl.step(tick));
  }
  ASSERT_TRUE(hit) << "driving into the wall must latch the emergency stop";
  auto refused = cl.request("reset");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, "bumper_pressed");
  // Lift the robot back into the corridor; the mode stays estop until reset.
  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 1.5}, {"heading_deg", 90.0}}));
  auto st = cl.request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["mode"], "estop");
  auto reset = cl.request("reset");
  ASSERT_TRUE(reset) << reset.error().message;
  st = cl.request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["mode"], "idle");
}

}  // namespace
}  // namespace obms
