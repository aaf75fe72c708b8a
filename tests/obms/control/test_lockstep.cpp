// Lock-step over the real TCP server: the loop waits for the client's step,
// runs faster than real time, and the same seed gives the same trace.
#include "tests/obms/daemon_fixture.hpp"
#include "tests/support/eventually.hpp"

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

// Issue 15, bug 1: the lock-step client is lost (it releases the lease or
// disconnects) while the loop waits for its step. The daemon must go back
// to its own clock and apply the operator-lost rule: wheels zero, teleop ->
// idle (reason operator_lost), every client told; a monitor sees lock-step
// off and the ticks running again.
enum class Loss { release, disconnect };

// The next event `name` whose field `key` is `value`, skipping earlier ones.
std::optional<proto::Event> wait_event_with(proto::Client& c, std::string_view name, const std::string& key,
                                            const std::string& value) {
  for (int i = 0; i < 20; ++i) {
    auto e = c.wait_event(name, 5s);
    if (!e) return std::nullopt;
    if (e->body.value(key, std::string()) == value) return e;
  }
  return std::nullopt;
}

void lose_the_stepping_client(Loss loss) {
  Config config = testing::sim_lockstep_config(5);
  config.control.lockstep_free_run = FreeRun::realtime;  // the daemon's own clock runs without a stepper
  RunningDaemon d(config);
  auto m = d.connect(proto::Role::monitor, "monitor");
  ASSERT_TRUE(m) << m.error().message;
  auto& mon = **m;
  auto c = d.connect(proto::Role::control, "stepper");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  ASSERT_TRUE(cl.set_mode("teleop"));
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(cl.step(tick));
  proto::Telemetry last;
  for (int i = 0; i < 20; ++i) {
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "no telemetry after tick " << tick;
    tick = t->tick;
    last = *t;
    ASSERT_TRUE(cl.drive(3.0, 3.0));
    ASSERT_TRUE(cl.step(tick));
  }
  auto t = cl.telemetry_after(tick, 5s);
  ASSERT_TRUE(t);
  tick = t->tick;
  ASSERT_EQ(t->mode, "teleop");
  ASSERT_TRUE(t->lockstep);
  ASSERT_GT(t->wheel_cmd_rad_s[0], 0.5) << "the stepper drives before it is lost";
  // Lost while the loop waits for its step of `tick`.
  if (loss == Loss::release) {
    ASSERT_TRUE(cl.request("release"));
  } else {
    c->reset();
  }

  auto lease = wait_event_with(mon, "lease", "reason", loss == Loss::release ? "released" : "disconnected");
  ASSERT_TRUE(lease);
  EXPECT_TRUE(lease->body["operator"].is_null());
  auto mode = wait_event_with(mon, "mode", "mode", "idle");
  ASSERT_TRUE(mode) << "the mode must leave teleop when the stepping operator is lost";
  EXPECT_EQ(mode->body["previous"], "teleop");
  EXPECT_EQ(mode->body["reason"], "operator_lost");
  std::optional<proto::Json> st;
  EXPECT_TRUE(obms_test::eventually([&] {
    auto r = mon.request("status");
    if (r) st = *r;
    return st && (*st)["lockstep"] == false;
  }, 5s)) << "status.lockstep stays true";
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["mode"], "idle");
  EXPECT_TRUE((*st)["operator"].is_null());

  // The clock runs on: a monitor (subscribed at any rate) receives ticks
  // again, with the wheels held at zero.
  ASSERT_TRUE(mon.subscribe(20.0));
  auto after = mon.telemetry_after(tick + 3, 5s);
  ASSERT_TRUE(after) << "no tick after " << tick << ": the clock stayed frozen";
  EXPECT_FALSE(after->lockstep);
  EXPECT_EQ(after->mode, "idle");
  EXPECT_EQ(after->wheel_cmd_rad_s, (std::array<double, 2>{0.0, 0.0}));
  EXPECT_FALSE(after->operator_info);
}

TEST(Lockstep, ReleasingTheLeaseEndsLockstepAndStopsTheRobot) { lose_the_stepping_client(Loss::release); }

TEST(Lockstep, DisconnectingEndsLockstepAndStopsTheRobot) { lose_the_stepping_client(Loss::disconnect); }

// Issue 15, bug 2: after lock-step steps that ran far ahead of the wall
// clock (here 200 ticks, 10 s of simulated time, stepped in well under
// that), `lockstep {enable:false}` must hand the clock back to its real-time
// free run at once: the free run used to wait until the wall clock caught
// up with the stepped time (a stall of seconds). The bound below is
// generous but far below that stall.
TEST(Lockstep, FreeRunResumesAtOnceAfterFastSteps) {
  Config config = testing::sim_lockstep_config(6);
  config.control.lockstep_free_run = FreeRun::realtime;
  RunningDaemon d(config);
  auto c = d.connect(proto::Role::control, "stepper");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  ASSERT_TRUE(cl.subscribe(config.control.rate_hz));  // every free-running tick too
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  constexpr int kSteps = 200;  // 10 s of simulated time at 20 Hz
  const auto stepping_began = std::chrono::steady_clock::now();
  for (int i = 0; i < kSteps; ++i) {
    ASSERT_TRUE(cl.step(tick));
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t);
    tick = t->tick;
  }
  const double stepped_s = kSteps / config.control.rate_hz;
  const double stepping_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - stepping_began).count();
  if (stepping_wall_s > stepped_s / 2) GTEST_SKIP() << "stepping took " << stepping_wall_s << " s: too slow a machine to show a stall";

  auto off = cl.request("lockstep", {{"enable", false}});
  ASSERT_TRUE(off);
  const auto resumed_at = std::chrono::steady_clock::now();
  const std::uint64_t off_tick = (*off)["tick"].get<std::uint64_t>();
  auto first = cl.telemetry_after(off_tick, std::chrono::milliseconds(static_cast<int>(1000 * (stepped_s - stepping_wall_s) / 2)));
  ASSERT_TRUE(first) << "no free-running tick: the clock stalls after lock-step";
  EXPECT_FALSE(first->lockstep);
  // No catch-up burst either: 10 more free-running ticks take at least
  // about 10 periods of wall time (a burst would deliver them back to back).
  // A loaded machine only makes them slower, so this bound cannot flake.
  std::uint64_t last = first->tick;
  while (last < first->tick + 10) {
    auto t = cl.telemetry_after(last, 5s);
    ASSERT_TRUE(t);
    last = t->tick;
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - resumed_at).count();
  EXPECT_GE(wall_s, (last - first->tick - 2) / config.control.rate_hz) << (last - first->tick) << " ticks in " << wall_s << " s";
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
