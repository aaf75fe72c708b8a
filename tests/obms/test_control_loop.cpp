// The lock-step clock's real-time free run (obms/control_loop.hpp,
// RealTimePacer): the deadline of the next free-running tick, on made-up
// time points (no waiting, no wall clock).
#include <gtest/gtest.h>

#include "obms/control_loop.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using Pacer = RealTimePacer;
const Pacer::Clock::time_point t0{};  // any origin: the pacer only adds and compares

TEST(RealTimePacer, PacedTicksKeepTheirCadence) {
  Pacer p(50ms, t0);
  EXPECT_EQ(p.deadline(), t0);
  p.after_tick(t0, true);
  EXPECT_EQ(p.deadline(), t0 + 50ms);
  // Woken 3 ms late, the tick ran at 53 ms and took 2: the next one is
  // still due at 100 ms, so the cadence does not drift.
  p.after_tick(t0 + 55ms, true);
  EXPECT_EQ(p.deadline(), t0 + 100ms);
}

// Issue 15, bug 2: 40 lock-stepped ticks, 1 ms of wall time apart (2 s of
// simulated time in 40 ms). Leaving lock-step then resumes one period after
// the last tick, not 2 s of wall time later.
TEST(RealTimePacer, LockSteppedTicksReanchorTheDeadline) {
  Pacer p(50ms, t0);
  for (int i = 0; i < 40; ++i) p.after_tick(t0 + i * 1ms, false);
  EXPECT_EQ(p.deadline(), t0 + 39ms + 50ms);
}

// The client stepped slowly, then turned lock-step off 1 s after its last
// tick: the first free tick is due at once, and the next a period after it
// (no catch-up burst for the second that passed).
TEST(RealTimePacer, FreeRunAfterASlowStepperHasNoBurst) {
  Pacer p(50ms, t0);
  p.after_tick(t0, false);
  const auto off = t0 + 1s;
  EXPECT_LE(p.deadline(), off);  // due at once
  p.after_tick(off, true);
  EXPECT_EQ(p.deadline(), off + 50ms);
}

TEST(RealTimePacer, ASlowTickStartsAgainFromNow) {
  Pacer p(50ms, t0);
  p.after_tick(t0, true);
  // The tick due at 50 ms ran until 180 ms: the next one is due at 230 ms,
  // not at once (100 and 150 ms are not made up).
  p.after_tick(t0 + 180ms, true);
  EXPECT_EQ(p.deadline(), t0 + 230ms);
}

}  // namespace
}  // namespace obms

// The real clock's absolute deadlines and overrun counting (issue 15):
// TickSchedule on made-up time points.
namespace obms {
namespace {

using namespace std::chrono_literals;
using Schedule = TickSchedule;
const Schedule::Clock::time_point s0{};

TEST(TickSchedule, DeadlinesAreAbsoluteSoLatenessDoesNotAccumulate) {
  Schedule s(50ms, s0);
  EXPECT_EQ(s.deadline(), s0);
  // Each tick wakes 3 ms late: every deadline stays on the 50 ms grid (a
  // relative sleep of one period would put tick 10 at 530 ms).
  for (int k = 0; k < 10; ++k) {
    const auto start = s.start_tick(s0 + k * 50ms + 3ms);
    EXPECT_EQ(start.late, 3ms);
    EXPECT_FALSE(start.overrun);
  }
  EXPECT_EQ(s.deadline(), s0 + 500ms);
  EXPECT_EQ(s.overruns(), 0u);
  EXPECT_EQ(s.worst_late(), 3ms);
  EXPECT_EQ(s.ticks(), 10u);
}

TEST(TickSchedule, AnEarlyStartIsNotLate) {
  Schedule s(50ms, s0);
  const auto start = s.start_tick(s0 - 1ms);
  EXPECT_EQ(start.late, 0ms);
  EXPECT_EQ(s.deadline(), s0 + 50ms);
}

// Late by exactly one period is the limit: the tick still ran before the
// next deadline had passed, so nothing was lost.
TEST(TickSchedule, LateByAtMostOnePeriodIsNotAnOverrun) {
  Schedule s(50ms, s0);
  const auto start = s.start_tick(s0 + 50ms);
  EXPECT_FALSE(start.overrun);
  EXPECT_EQ(start.late, 50ms);
  EXPECT_EQ(s.overruns(), 0u);
  // The cadence is kept: the next tick is due at once.
  EXPECT_EQ(s.deadline(), s0 + 50ms);
}

TEST(TickSchedule, LateByMoreThanAPeriodIsCountedAndStartsAgainFromThatTick) {
  Schedule s(50ms, s0);
  (void)s.start_tick(s0);
  // Due at 50 ms, started at 181 ms: an overrun, and the next tick is due a
  // period after it, not at once (no burst for the lost ones at 100, 150 ms).
  const auto start = s.start_tick(s0 + 181ms);
  EXPECT_TRUE(start.overrun);
  EXPECT_EQ(start.late, 131ms);
  EXPECT_EQ(s.overruns(), 1u);
  EXPECT_EQ(s.deadline(), s0 + 231ms);
  // Back on time from there: no further overrun.
  EXPECT_FALSE(s.start_tick(s0 + 231ms).overrun);
  EXPECT_EQ(s.deadline(), s0 + 281ms);
  EXPECT_EQ(s.overruns(), 1u);
  EXPECT_EQ(s.worst_late(), 131ms);
}

TEST(TickSchedule, EveryOverrunIsCounted) {
  Schedule s(10ms, s0);
  auto now = s0;
  for (int k = 0; k < 5; ++k) {
    now = s.deadline() + 25ms;  // each tick 25 ms late at a 10 ms period
    EXPECT_TRUE(s.start_tick(now).overrun);
  }
  EXPECT_EQ(s.overruns(), 5u);
  EXPECT_EQ(s.deadline(), now + 10ms);
}

}  // namespace
}  // namespace obms
