// OperatorLease on its own (issue 26): the control thread's copy of who
// holds the operator lease. The io thread posts every change with a new
// epoch (Blackboard::set_lease); the supervisor calls update() on every tick
// and treats a true answer as "the operator changed" (the old holder is
// lost, seq numbers start again, the neutral latch is set). So a repeated
// post of the same lease must not look like a change, and any new epoch
// must, even when the same client holds the lease again.

#include <gtest/gtest.h>

#include <cstdint>

#include "obms/control/operator_lease.hpp"

namespace obms {
namespace {

constexpr std::uint64_t kAlice = 7;
constexpr std::uint64_t kBob = 9;

TEST(OperatorLease, StartsHeldByNobody) {
  const OperatorLease lease;
  EXPECT_EQ(lease.epoch(), 0u);
  EXPECT_EQ(lease.holder(), 0u);
  EXPECT_FALSE(lease.held_by(kAlice));
  // Client id 0 means "nobody": it never holds the lease.
  EXPECT_FALSE(lease.held_by(0));
}

TEST(OperatorLease, ANewEpochIsAChangeOfHands) {
  OperatorLease lease;
  EXPECT_TRUE(lease.update(1, kAlice));
  EXPECT_EQ(lease.epoch(), 1u);
  EXPECT_EQ(lease.holder(), kAlice);
  EXPECT_TRUE(lease.held_by(kAlice));
  EXPECT_FALSE(lease.held_by(kBob));

  EXPECT_TRUE(lease.update(2, kBob));  // takeover
  EXPECT_EQ(lease.holder(), kBob);
  EXPECT_TRUE(lease.held_by(kBob));
  EXPECT_FALSE(lease.held_by(kAlice));
}

TEST(OperatorLease, TheSameLeasePostedAgainIsNoChange) {
  OperatorLease lease;
  ASSERT_TRUE(lease.update(3, kAlice));
  // Every tick copies the blackboard: an unchanged lease must not count as
  // the operator leaving (that would zero the wheels on every tick).
  for (int tick = 0; tick < 5; ++tick) EXPECT_FALSE(lease.update(3, kAlice));
  EXPECT_TRUE(lease.held_by(kAlice));
}

TEST(OperatorLease, TheSameClientOnANewEpochIsANewLease) {
  OperatorLease lease;
  ASSERT_TRUE(lease.update(1, kAlice));
  // Alice released and took the lease back between two ticks: her seq
  // numbers started again, so the supervisor must see the change.
  EXPECT_TRUE(lease.update(3, kAlice));
  EXPECT_EQ(lease.epoch(), 3u);
  EXPECT_TRUE(lease.held_by(kAlice));
}

TEST(OperatorLease, AReleaseLeavesNobodyHoldingIt) {
  OperatorLease lease;
  ASSERT_TRUE(lease.update(1, kAlice));
  EXPECT_TRUE(lease.update(2, 0));  // release, disconnect or silence
  EXPECT_EQ(lease.holder(), 0u);
  EXPECT_FALSE(lease.held_by(kAlice));
  EXPECT_FALSE(lease.held_by(0));
}

}  // namespace
}  // namespace obms
