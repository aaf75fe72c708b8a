// LeaseKeeper: the one owner of the operator lease (issue 26). Each way the
// lease changes hands, and above all: an event about a client that does not
// hold the lease changes nothing (bug 1: the old holder leaving after a
// takeover ended the new holder's lease).
#include <gtest/gtest.h>

#include "obms/net/lease_keeper.hpp"

namespace obms {
namespace {

using Verdict = LeaseAdmission::Verdict;

TEST(LeaseKeeper, TheFirstControlClientGetsTheLease) {
  LeaseKeeper k(true);
  EXPECT_EQ(k.holder(), 0u);
  const auto a = k.admit(3, false);
  EXPECT_EQ(a.verdict, Verdict::granted);
  ASSERT_TRUE(a.change);
  EXPECT_EQ(a.change->previous, 0u);
  EXPECT_EQ(a.change->holder, 3u);
  EXPECT_EQ(a.change->reason, LeaseReason::granted);
  EXPECT_TRUE(k.held_by(3));
  EXPECT_FALSE(k.held_by(0));
}

TEST(LeaseKeeper, ASecondClientIsRefusedWithoutTakeover) {
  LeaseKeeper k(true);
  (void)k.admit(3, false);
  const auto a = k.admit(4, false);
  EXPECT_EQ(a.verdict, Verdict::held);
  EXPECT_FALSE(a.admitted());
  EXPECT_FALSE(a.change);
  EXPECT_EQ(a.holder, 3u);
  EXPECT_TRUE(k.held_by(3));
}

TEST(LeaseKeeper, TakeoverDisabledIsItsOwnVerdict) {
  LeaseKeeper k(false);
  (void)k.admit(3, false);
  const auto a = k.admit(4, true);
  EXPECT_EQ(a.verdict, Verdict::takeover_disabled);
  EXPECT_TRUE(k.held_by(3));
}

TEST(LeaseKeeper, TakeoverMovesTheLeaseAndNamesThePreviousHolder) {
  LeaseKeeper k(true);
  (void)k.admit(3, false);
  const auto a = k.admit(4, true);
  EXPECT_EQ(a.verdict, Verdict::taken_over);
  ASSERT_TRUE(a.change);
  EXPECT_EQ(a.change->previous, 3u);
  EXPECT_EQ(a.change->holder, 4u);
  EXPECT_EQ(a.change->reason, LeaseReason::taken_over);
  EXPECT_TRUE(k.held_by(4));
}

TEST(LeaseKeeper, TheOldHolderLeavingAfterATakeoverChangesNothing) {
  LeaseKeeper k(true);
  (void)k.admit(3, false);
  (void)k.admit(4, true);
  EXPECT_FALSE(k.disconnected(3));
  EXPECT_FALSE(k.release(3));
  EXPECT_FALSE(k.timed_out(3));
  EXPECT_TRUE(k.held_by(4));
}

TEST(LeaseKeeper, TheHolderLeavingEndsTheLease) {
  for (const auto reason : {LeaseReason::disconnected, LeaseReason::released, LeaseReason::timed_out}) {
    LeaseKeeper k(true);
    (void)k.admit(7, false);
    std::optional<LeaseChange> c;
    if (reason == LeaseReason::disconnected) c = k.disconnected(7);
    if (reason == LeaseReason::released) c = k.release(7);
    if (reason == LeaseReason::timed_out) c = k.timed_out(7);
    ASSERT_TRUE(c) << to_string(reason);
    EXPECT_EQ(c->previous, 7u);
    EXPECT_EQ(c->holder, 0u);
    EXPECT_EQ(c->reason, reason);
    EXPECT_EQ(k.holder(), 0u);
    // Once ended, the next control client gets it without takeover.
    EXPECT_EQ(k.admit(8, false).verdict, Verdict::granted);
  }
}

TEST(LeaseKeeper, EventsAboutNobodyOrStrangersChangeNothing) {
  LeaseKeeper k(true);
  EXPECT_FALSE(k.disconnected(0));
  EXPECT_FALSE(k.release(5));
  (void)k.admit(2, false);
  EXPECT_FALSE(k.disconnected(9));
  EXPECT_TRUE(k.held_by(2));
}

TEST(LeaseKeeper, ReasonsHaveTheirWireNames) {
  EXPECT_STREQ(to_string(LeaseReason::granted), "granted");
  EXPECT_STREQ(to_string(LeaseReason::taken_over), "taken_over");
  EXPECT_STREQ(to_string(LeaseReason::released), "released");
  EXPECT_STREQ(to_string(LeaseReason::disconnected), "disconnected");
  EXPECT_STREQ(to_string(LeaseReason::timed_out), "timed_out");
}

}  // namespace
}  // namespace obms
