#include <gtest/gtest.h>

#include "common/clock.hpp"

using namespace std::chrono_literals;

TEST(SimClock, StartsAtZeroAndMovesOnlyWhenTold) {
  common::SimClock clock;
  EXPECT_EQ(clock.now(), 0ns);
  clock.advance(50ms);
  EXPECT_EQ(clock.now(), 50ms);
  clock.sleep_until(120ms);  // jumps, never waits
  EXPECT_EQ(clock.now(), 120ms);
}

TEST(SimClock, NeverGoesBackwards) {
  common::SimClock clock;
  clock.advance(10ms);
  clock.sleep_until(5ms);
  clock.advance(-3ms);
  EXPECT_EQ(clock.now(), 10ms);
}

TEST(Seconds, RoundTripsThroughDuration) {
  EXPECT_EQ(common::from_seconds(0.05), 50ms);
  EXPECT_DOUBLE_EQ(common::to_seconds(250ms), 0.25);
}
