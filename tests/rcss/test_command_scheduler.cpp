// The resend scheduler with time passed in (a common::SimClock): no sleeps.
#include <gtest/gtest.h>

#include "common/clock.hpp"
#include "rcss/command_scheduler.hpp"

namespace {

using namespace std::chrono_literals;
using rcss::CommandScheduler;
using rcss::WheelCommand;

struct SchedulerFixture : ::testing::Test {
  common::SimClock clock;
  CommandScheduler scheduler;  // 50 ms resend, 10 ms minimum interval
  std::optional<WheelCommand> at(common::Duration t, WheelCommand desired) {
    clock.sleep_until(t);
    return scheduler.poll(clock.now(), desired);
  }
};

TEST_F(SchedulerFixture, FirstPollSendsAtOnce) {
  const auto sent = at(0ms, {1.0, 1.0});
  ASSERT_TRUE(sent.has_value());
  EXPECT_EQ(*sent, (WheelCommand{1.0, 1.0}));
}

TEST_F(SchedulerFixture, UnchangedCommandIsResentEvery50ms) {
  ASSERT_TRUE(at(0ms, {1.0, 1.0}));
  EXPECT_FALSE(at(20ms, {1.0, 1.0}));
  EXPECT_FALSE(at(49ms, {1.0, 1.0}));
  EXPECT_EQ(scheduler.next_due(), common::Duration(50ms));
  EXPECT_TRUE(at(50ms, {1.0, 1.0}));
  EXPECT_FALSE(at(99ms, {1.0, 1.0}));
  EXPECT_TRUE(at(100ms, {1.0, 1.0}));
  // One second of a still stick: 20 sends (0, 50, ..., 950 ms).
  int sends = 0;
  scheduler.reset();
  for (int ms = 1000; ms < 2000; ++ms) {
    if (at(common::Duration(std::chrono::milliseconds(ms)), {1.0, 1.0})) ++sends;
  }
  EXPECT_EQ(sends, 20);
}

TEST_F(SchedulerFixture, ChangedCommandGoesOutAfterMinInterval) {
  ASSERT_TRUE(at(0ms, {1.0, 1.0}));
  EXPECT_FALSE(at(5ms, {2.0, 2.0}));
  EXPECT_EQ(scheduler.next_due(), common::Duration(10ms));
  const auto sent = at(10ms, {2.0, 2.0});
  ASSERT_TRUE(sent);
  EXPECT_EQ(*sent, (WheelCommand{2.0, 2.0}));
  EXPECT_EQ(scheduler.next_due(), common::Duration(60ms));
}

TEST_F(SchedulerFixture, StopNeverWaits) {
  ASSERT_TRUE(at(0ms, {3.0, 3.0}));
  const auto sent = at(1ms, {0.0, 0.0});
  ASSERT_TRUE(sent);
  EXPECT_TRUE(sent->is_zero());
}

TEST_F(SchedulerFixture, ZeroIsAlsoResentAtTheFixedRate) {
  ASSERT_TRUE(at(0ms, {0.0, 0.0}));
  EXPECT_FALSE(at(30ms, {0.0, 0.0}));
  EXPECT_TRUE(at(50ms, {0.0, 0.0}));
}

TEST_F(SchedulerFixture, ResetSendsAgainAtOnce) {
  ASSERT_TRUE(at(0ms, {1.0, 1.0}));
  scheduler.reset();
  EXPECT_FALSE(scheduler.last_sent().has_value());
  EXPECT_TRUE(at(1ms, {1.0, 1.0}));
}

TEST(Scheduler, CustomRate) {
  CommandScheduler s({100ms, 0ms});
  ASSERT_TRUE(s.poll(0ms, {1, 1}));
  EXPECT_FALSE(s.poll(99ms, {1, 1}));
  EXPECT_TRUE(s.poll(100ms, {1, 1}));
  EXPECT_TRUE(s.poll(100ms, {2, 1}));  // min interval 0: a change goes out at once
}

}  // namespace
