// OperatorGate on its own (issue 26): the deadman and the neutral latch of
// PROTOCOL.md section 6 and DESIGN.md safety rules 2-4, tick by tick on a
// SimClock. The gate's input is the operator's mailbox as the control thread
// copies it from the blackboard (OperatorInput); Mailbox below fills it the
// way Blackboard::post_drive() stores an accepted command, so each test can
// also hand the gate what the blackboard would have refused (a command that
// raced a stop between two ticks).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "common/clock.hpp"
#include "obms/control/operator_gate.hpp"
#include "obms/control/operator_lease.hpp"

namespace obms {
namespace {

constexpr double kDeadmanS = 0.5;   // [s] PROTOCOL.md's default deadman_s
constexpr double kPeriodS = 0.05;   // [s] one tick at 20 Hz
constexpr double kNeutralRadS = 0.05;

// The operator's side of the blackboard for one lease.
struct Mailbox {
  OperatorInput in;

  explicit Mailbox(std::uint64_t epoch, std::uint64_t holder = 7) {
    in.lease_epoch = epoch;
    in.holder = holder;
  }
  // Stores a command received at `t` [ns] (what post_drive does once it accepted it).
  void send(std::uint64_t seq, double left, double right, common::Duration t) {
    in.has_command = true;
    in.command = hal::WheelCommand{left, right};
    in.seq = seq;
    in.received_t = t;
    if (std::fabs(left) <= kNeutralRadS && std::fabs(right) <= kNeutralRadS) {
      in.neutral_seen = true;
      in.neutral_seq = seq;
    }
  }
};

// A gate on a simulated clock, ticking as the control loop does.
struct GateClock {
  OperatorGate gate{kDeadmanS};
  common::SimClock clock;

  void advance(double s) { clock.advance(common::from_seconds(s)); }
  GateDecision teleop(const OperatorInput& in) { return gate.decide(clock.now(), in, DrivePolicy::operator_drives, true); }
  GateDecision autonomous(const OperatorInput& in) {
    return gate.decide(clock.now(), in, DrivePolicy::operator_overrides, true);
  }
};

// Lease 1 taken, neutral given and applied: the operator drives.
void drive_ready(GateClock& g, Mailbox& m) {
  g.gate.new_lease(m.in.lease_epoch);
  m.send(1, 0.0, 0.0, g.clock.now());
  ASSERT_TRUE(g.teleop(m.in).command.has_value());
  ASSERT_FALSE(g.gate.neutral_required());
}

TEST(OperatorGate, StartsLatchedSoTheFirstCommandMustBeNeutral) {
  GateClock g;
  Mailbox m(1);
  g.gate.new_lease(1);
  EXPECT_TRUE(g.gate.neutral_required());
  m.send(0, 1.0, 1.0, g.clock.now());  // seq 0 is a legal first seq of a lease
  const GateDecision refused = g.teleop(m.in);
  EXPECT_FALSE(refused.command.has_value());
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_FALSE(g.gate.last_applied_seq().has_value());

  m.send(1, 0.0, 0.0, g.clock.now());
  const GateDecision neutral = g.teleop(m.in);
  ASSERT_TRUE(neutral.command.has_value());
  EXPECT_FALSE(g.gate.neutral_required());
  m.send(2, 1.0, 1.0, g.clock.now());
  const GateDecision moving = g.teleop(m.in);
  ASSERT_TRUE(moving.command.has_value());
  EXPECT_EQ(moving.command->left_rad_s, 1.0);
  EXPECT_EQ(g.gate.last_applied_seq(), 2u);
}

TEST(OperatorGate, AfterAStopOnlyANeutralCommandFromTheLatchesFirstSeqOnReleasesIt) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(5, 1.0, 1.0, g.clock.now());
  ASSERT_TRUE(g.teleop(m.in).command.has_value());

  // A stop (estop reset, entering teleop, ...) while seq 5 is the latest.
  g.gate.require_neutral(m.in);
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.lease_epoch(), 1u);
  EXPECT_EQ(g.gate.first_counting_seq(), 6u);
  // The command that was in force before the stop is no longer.
  EXPECT_FALSE(g.teleop(m.in).command.has_value());

  // A non-neutral command after the stop (one that raced the stop past the
  // blackboard's own check): refused, the latch stays.
  g.advance(kPeriodS);
  Mailbox raced = m;
  raced.send(6, 1.0, 1.0, g.clock.now());
  EXPECT_FALSE(g.teleop(raced.in).command.has_value());
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.last_applied_seq(), 5u);

  // Neutral at exactly the first counting seq releases it (seq >= first).
  m.send(6, 0.0, 0.0, g.clock.now());
  EXPECT_TRUE(g.teleop(m.in).command.has_value());
  EXPECT_FALSE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.last_applied_seq(), 6u);
}

TEST(OperatorGate, ANeutralCommandFromBeforeTheStopDoesNotReleaseTheLatch) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(4, 0.0, 0.0, g.clock.now());  // neutral, then the stop
  ASSERT_TRUE(g.teleop(m.in).command.has_value());
  g.gate.require_neutral(m.in);
  ASSERT_EQ(g.gate.first_counting_seq(), 5u);

  // Still fresh, still neutral, but sent before the stop: it says nothing
  // about what the operator does now.
  g.advance(kPeriodS);
  EXPECT_FALSE(g.teleop(m.in).command.has_value());
  EXPECT_TRUE(g.gate.neutral_required());
  // A non-neutral one after the stop, with that old neutral still the
  // latest neutral seen on the lease: refused too.
  m.send(5, 1.0, 1.0, g.clock.now());
  EXPECT_FALSE(g.teleop(m.in).command.has_value());
  EXPECT_TRUE(g.gate.neutral_required());
}

TEST(OperatorGate, ANeutralAfterTheStopCountsEvenWhenANewerCommandAlreadyReplacedIt) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(3, 1.0, 1.0, g.clock.now());
  ASSERT_TRUE(g.teleop(m.in).command.has_value());
  g.gate.require_neutral(m.in);  // first counting seq 4

  // Between two ticks the operator sent neutral (4) and moved on (5): the
  // mailbox holds only 5, but neutral_seq says 4 arrived after the stop.
  g.advance(kPeriodS);
  m.send(4, 0.0, 0.0, g.clock.now());
  m.send(5, 0.8, 0.8, g.clock.now());
  const GateDecision d = g.teleop(m.in);
  ASSERT_TRUE(d.command.has_value());
  EXPECT_EQ(d.command->left_rad_s, 0.8);
  EXPECT_FALSE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.last_applied_seq(), 5u);
}

TEST(OperatorGate, DeadmanZeroesAfterDeadmanSecondsOfSilenceAndLatches) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(2, 1.0, 1.0, g.clock.now());  // received at t0
  ASSERT_TRUE(g.teleop(m.in).command.has_value());

  // In force for deadman_s: 10 ticks of 0.05 s, the last at exactly t0 + 0.5 s.
  for (int i = 1; i <= 10; ++i) {
    g.advance(kPeriodS);
    const GateDecision d = g.teleop(m.in);
    ASSERT_TRUE(d.command.has_value()) << "tick " << i;
    EXPECT_FALSE(d.deadman);
    EXPECT_FALSE(d.deadman_stop);
  }
  EXPECT_EQ(g.gate.deadman_trips(), 0u);

  // One tick later the command is stale: a deadman stop, counted once.
  g.advance(kPeriodS);
  const GateDecision trip = g.teleop(m.in);
  EXPECT_FALSE(trip.command.has_value());
  EXPECT_TRUE(trip.deadman_stop);
  EXPECT_TRUE(trip.deadman);
  EXPECT_EQ(g.gate.deadman_trips(), 1u);
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.first_counting_seq(), 3u);

  g.advance(kPeriodS);
  const GateDecision after = g.teleop(m.in);
  EXPECT_FALSE(after.deadman_stop);  // the stop is the one tick it tripped on
  EXPECT_TRUE(after.deadman);
  EXPECT_EQ(g.gate.deadman_trips(), 1u);

  // The operator comes back: a moving command is refused, neutral first.
  m.send(3, 1.0, 1.0, g.clock.now());
  EXPECT_FALSE(g.teleop(m.in).command.has_value());
  m.send(4, 0.0, 0.0, g.clock.now());
  EXPECT_TRUE(g.teleop(m.in).command.has_value());
  m.send(5, 1.0, 1.0, g.clock.now());
  EXPECT_TRUE(g.teleop(m.in).command.has_value());
}

TEST(OperatorGate, ACommandThatWasNeverInForceIsNoDeadmanTrip) {
  GateClock g;
  Mailbox m(1);
  g.gate.new_lease(1);
  m.send(1, 0.0, 0.0, g.clock.now());
  // The operator's only command is already old when teleop starts looking.
  g.advance(2 * kDeadmanS);
  const GateDecision d = g.teleop(m.in);
  EXPECT_FALSE(d.command.has_value());
  EXPECT_TRUE(d.deadman);
  EXPECT_FALSE(d.deadman_stop);
  EXPECT_EQ(g.gate.deadman_trips(), 0u);
}

TEST(OperatorGate, NoCommandInTeleopIsTheDeadmanButNotInAutonomous) {
  GateClock g;
  Mailbox m(1);
  g.gate.new_lease(1);
  EXPECT_TRUE(g.teleop(m.in).deadman);
  EXPECT_FALSE(g.autonomous(m.in).deadman);
}

TEST(OperatorGate, AnInterventionThatEndsHandsBackWithoutDeadmanOrLatch) {
  GateClock g;
  Mailbox m(1);
  g.gate.new_lease(1);
  m.send(1, 0.0, 0.0, g.clock.now());
  ASSERT_TRUE(g.autonomous(m.in).command.has_value());
  m.send(2, 0.6, 0.6, g.clock.now());
  ASSERT_TRUE(g.autonomous(m.in).command.has_value());

  g.advance(kDeadmanS + kPeriodS);  // the operator stops intervening
  const GateDecision d = g.autonomous(m.in);
  EXPECT_FALSE(d.command.has_value());  // the network drives again
  EXPECT_FALSE(d.deadman_stop);
  EXPECT_FALSE(d.deadman);
  EXPECT_EQ(g.gate.deadman_trips(), 0u);
  EXPECT_FALSE(g.gate.neutral_required());

  // A new intervention needs no neutral first.
  m.send(3, -0.4, 0.4, g.clock.now());
  const GateDecision again = g.autonomous(m.in);
  ASSERT_TRUE(again.command.has_value());
  EXPECT_EQ(again.command->right_rad_s, 0.4);
}

TEST(OperatorGate, NoCommandIsInForceWhileStoppedOrInAModeThatRefusesDrive) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(2, 1.0, 1.0, g.clock.now());
  const GateDecision stopped = g.gate.decide(g.clock.now(), m.in, DrivePolicy::operator_drives, false);
  EXPECT_FALSE(stopped.command.has_value());
  EXPECT_FALSE(stopped.deadman);  // estop/fault hold the wheels, not the deadman
  const GateDecision idle = g.gate.decide(g.clock.now(), m.in, DrivePolicy::none, true);
  EXPECT_FALSE(idle.command.has_value());
  EXPECT_FALSE(idle.deadman);
  EXPECT_EQ(g.gate.last_applied_seq(), 1u);  // neither applied seq 2
}

TEST(OperatorGate, TheOperatorLeavingLatchesAndItsSilenceIsNoDeadmanTrip) {
  GateClock g;
  Mailbox m(1);
  drive_ready(g, m);
  m.send(2, 1.0, 1.0, g.clock.now());
  ASSERT_TRUE(g.teleop(m.in).command.has_value());
  g.gate.operator_lost(m.in);
  EXPECT_TRUE(g.gate.neutral_required());
  g.advance(kDeadmanS + kPeriodS);
  const GateDecision d = g.teleop(m.in);
  EXPECT_FALSE(d.command.has_value());
  EXPECT_FALSE(d.deadman_stop);
  EXPECT_EQ(g.gate.deadman_trips(), 0u);
}

// The supervisor's lease change (Supervisor::sync_lease): the previous
// holder is lost, then the gate follows the new lease.
void change_lease(OperatorLease& lease, OperatorGate& gate, const OperatorInput& copy, std::uint64_t epoch,
                  std::uint64_t holder) {
  const std::uint64_t before = lease.holder();
  ASSERT_TRUE(lease.update(epoch, holder));
  if (before != 0) gate.operator_lost(copy);
  gate.new_lease(lease.epoch());
}

TEST(OperatorGate, ALeaseChangeForgetsTheOldHoldersCommand) {
  GateClock g;
  OperatorLease lease;
  Mailbox old_holder(1, 7);
  ASSERT_TRUE(lease.update(1, 7));
  drive_ready(g, old_holder);
  old_holder.send(100, 1.0, 1.0, g.clock.now());
  ASSERT_TRUE(g.teleop(old_holder.in).command.has_value());

  // Client 9 takes over. The copy the control thread still holds is the old
  // holder's fresh, non-neutral command: it must not drive for the new one.
  change_lease(lease, g.gate, old_holder.in, 2, 9);
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.lease_epoch(), 2u);
  EXPECT_FALSE(g.teleop(old_holder.in).command.has_value());
  // Not even a neutral command of the old lease counts on the new one.
  old_holder.send(101, 0.0, 0.0, g.clock.now());
  EXPECT_FALSE(g.teleop(old_holder.in).command.has_value());
  EXPECT_TRUE(g.gate.neutral_required());

  // The new holder's seq numbers start again: its neutral seq 1 is newer
  // than any stop before its lease, although 1 < 100.
  Mailbox new_holder(2, 9);
  new_holder.send(1, 0.0, 0.0, g.clock.now());
  EXPECT_TRUE(g.teleop(new_holder.in).command.has_value());
  new_holder.send(2, 0.5, 0.5, g.clock.now());
  const GateDecision d = g.teleop(new_holder.in);
  ASSERT_TRUE(d.command.has_value());
  EXPECT_EQ(d.command->left_rad_s, 0.5);
}

TEST(OperatorGate, AStopSeenThroughTheOldLeasesCopyDoesNotMoveTheNewLeasesLatch) {
  GateClock g;
  Mailbox old_holder(1, 7);
  drive_ready(g, old_holder);
  old_holder.send(50, 1.0, 1.0, g.clock.now());
  ASSERT_TRUE(g.teleop(old_holder.in).command.has_value());
  g.gate.new_lease(2);
  // A stop between the lease change and the next copy from the blackboard
  // (issue 15): the copy still names lease 1's seq 50.
  g.gate.require_neutral(old_holder.in);
  EXPECT_TRUE(g.gate.neutral_required());
  EXPECT_EQ(g.gate.first_counting_seq(), 0u);

  Mailbox new_holder(2, 9);
  new_holder.send(1, 0.0, 0.0, g.clock.now());
  EXPECT_TRUE(g.teleop(new_holder.in).command.has_value());
  EXPECT_FALSE(g.gate.neutral_required());
}

}  // namespace
}  // namespace obms
