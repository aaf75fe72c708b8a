// What PROTOCOL.md promises, checked over real TCP against an in-process
// daemon (issue 15): sequence numbers per lease, refused drive commands said
// so, back-pressure on pipelined requests, and the points where the spec and
// the daemon used to disagree. Lock-step (simulated clock) wherever time
// matters, so nothing here depends on the machine's speed.

#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

// Steps the lock-step loop once (after `tick`) and returns the telemetry of
// the next tick.
proto::Telemetry step_once(proto::Client& c, std::uint64_t& tick) {
  EXPECT_TRUE(c.step(tick));
  auto t = c.telemetry_after(tick, 5s);
  EXPECT_TRUE(t) << "no telemetry after tick " << tick;
  if (!t) return {};
  tick = t->tick;
  return *t;
}

// Enables lock-step for `c`; returns the current tick.
std::uint64_t start_lockstep(proto::Client& c) {
  auto ls = c.request("lockstep", {{"enable", true}});
  EXPECT_TRUE(ls) << ls.error().message;
  return ls ? (*ls)["tick"].get<std::uint64_t>() : 0;
}

// Issue 15, bug 3: after a takeover the new holder's seq numbers start
// again; its commands were acknowledged but never applied while their seq was
// at or below the previous holder's last one.
TEST(ProtocolContract, NewOperatorDrivesWithItsOwnSeqAfterTakeover) {
  RunningDaemon d(testing::sim_lockstep_config(3));
  auto a = d.connect(proto::Role::control, "alice");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE((*a)->set_mode("teleop"));
  std::uint64_t tick = start_lockstep(**a);
  for (std::uint64_t seq = 1; seq <= 100; ++seq) {
    const double v = seq == 1 ? 0.0 : 1.0;
    auto r = (*a)->request("drive", {{"seq", seq}, {"left", v}, {"right", v}});
    ASSERT_TRUE(r) << "seq " << seq << ": " << r.error().message;
    const auto t = step_once(**a, tick);
    if (seq == 100) {
      EXPECT_EQ(t.seq, 100u);
      EXPECT_GT(t.wheel_cmd_rad_s[0], 0.0) << "alice drives";
    }
  }

  auto b = d.connect(proto::Role::control, "bob", {}, /*takeover=*/true);
  ASSERT_TRUE(b) << b.error().message;
  ASSERT_TRUE((*a)->wait_event("lease_lost", 5s));
  // Alice's teleop ended with her lease; bob enters it again before any tick.
  ASSERT_TRUE((*b)->set_mode("teleop"));
  tick = start_lockstep(**b);
  auto neutral = (*b)->request("drive", {{"seq", 1}, {"left", 0.0}, {"right", 0.0}});
  ASSERT_TRUE(neutral) << neutral.error().message;
  EXPECT_EQ((*neutral)["seq"], 1);
  auto t = step_once(**b, tick);
  EXPECT_FALSE(t.neutral_required) << "bob's neutral seq 1 must clear the latch";
  const auto start = t.truth;
  ASSERT_TRUE(start);
  for (std::uint64_t seq = 2; seq <= 21; ++seq) {
    auto r = (*b)->request("drive", {{"seq", seq}, {"left", 2.0}, {"right", 2.0}});
    ASSERT_TRUE(r) << "seq " << seq << ": " << r.error().message;
    t = step_once(**b, tick);
    EXPECT_EQ(t.seq, seq) << "bob's command is the one applied";
  }
  EXPECT_FALSE(t.neutral_required);
  EXPECT_GT(t.wheel_cmd_rad_s[0], 1.0);
  ASSERT_TRUE(t.truth);
  EXPECT_GT(std::hypot(t.truth->x_m - start->x_m, t.truth->y_m - start->y_m), 0.05) << "the robot moved";
}

// Issue 15, bug 3: a command that is not applied is not acknowledged. While
// the neutral latch is set a non-neutral drive is refused with
// neutral_required, and no operator command is in force (operator_cmd_rad_s
// null).
TEST(ProtocolContract, DriveWhileNeutralIsRequiredIsRefusedAndNoOperatorCommandIsInForce) {
  RunningDaemon d(testing::sim_lockstep_config(4));
  auto c = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE((*c)->set_mode("teleop"));
  std::uint64_t tick = start_lockstep(**c);
  auto refused = (*c)->request("drive", {{"seq", 1}, {"left", 2.0}, {"right", 2.0}});
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, "neutral_required");
  // Without an id the refusal is an error line with id null.
  ASSERT_TRUE((*c)->send("drive", {{"seq", 2}, {"left", 2.0}, {"right", 2.0}}));
  auto e = (*c)->wait_event("error", 5s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->body["error"]["code"], "neutral_required");
  EXPECT_TRUE(e->body["id"].is_null());
  auto t = step_once(**c, tick);
  EXPECT_TRUE(t.neutral_required);
  EXPECT_FALSE(t.operator_cmd_rad_s) << "no operator command is in force while neutral is required";
  EXPECT_EQ(t.wheel_cmd_rad_s[0], 0.0);
  EXPECT_FALSE(t.seq);
  // A refused command does not use up its seq: 1 is still free.
  auto ok = (*c)->request("drive", {{"seq", 1}, {"left", 0.0}, {"right", 0.0}});
  ASSERT_TRUE(ok) << ok.error().message;
  // Accepted right after the neutral one, before any tick: it will be applied.
  auto go = (*c)->request("drive", {{"seq", 2}, {"left", 2.0}, {"right", 2.0}});
  ASSERT_TRUE(go) << go.error().message;
  t = step_once(**c, tick);
  EXPECT_FALSE(t.neutral_required);
  ASSERT_TRUE(t.operator_cmd_rad_s);
  EXPECT_EQ((*t.operator_cmd_rad_s)[0], 2.0);
  EXPECT_EQ(t.seq, 2u);
}


}  // namespace
}  // namespace obms
