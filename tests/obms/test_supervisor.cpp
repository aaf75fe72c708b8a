#include <gtest/gtest.h>

#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using testing::Harness;

constexpr std::uint64_t kOperator = 7;

// Lease held by kOperator, teleop entered, neutral given, then one command.
void drive_ready(Harness& h) {
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
  h.tick();
  ASSERT_FALSE(h.supervisor->snapshot().neutral_required);
}

TEST(Supervisor, StartsIdleWithWheelsAtZero) {
  Harness h;
  ASSERT_TRUE(h.started);
  h.ticks(3);
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.supervisor->ticks(), 3u);
}

TEST(Supervisor, TeleopAppliesCommandWithinAccelerationLimit) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 3.0, 3.0));
  h.tick();
  // 12 rad/s^2 * 0.05 s = 0.6 rad/s per tick from rest.
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  ASSERT_TRUE(h.drive(kOperator, 3, 3.0, 3.0));
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 1.2, 1e-12);
  EXPECT_EQ(h.supervisor->snapshot().last_applied_seq, 3u);
}
}  // namespace
}  // namespace obms
