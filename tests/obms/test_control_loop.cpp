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
