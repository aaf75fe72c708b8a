// HealthWatch: the one place every board driver keeps its health, so the
// counters a status page shows mean the same for serial, CAN and I2C parts.
#include <gtest/gtest.h>

#include "hal/boards/part.hpp"

using namespace std::chrono_literals;
using hal::boards::HealthWatch;

TEST(HealthWatch, ALongSilenceCountsOneTimeoutNotOnePerRead) {
  HealthWatch w;
  w.restart(0s);
  w.record(true, true, 0);
  for (int i = 0; i < 50; ++i) w.record(false, false, 0);
  EXPECT_EQ(w.health().timeouts, 1u);
  EXPECT_FALSE(w.ok());
  w.record(true, true, 0);  // back
  w.record(false, false, 0);  // silent again: a second silence
  EXPECT_EQ(w.health().timeouts, 2u);
}

TEST(HealthWatch, AFaultWhileFreshIsNotOkButNoTimeout) {
  HealthWatch w;
  w.restart(0s);
  w.record(/*fresh=*/true, /*ok=*/false, 3);
  EXPECT_FALSE(w.ok());
  EXPECT_EQ(w.health().timeouts, 0u);
  EXPECT_EQ(w.health().bad_frames, 3u);
}

TEST(HealthWatch, GraceLastsUntilTheFirstDataOrTheTimeout) {
  HealthWatch w;
  w.restart(10s);
  EXPECT_TRUE(w.in_grace(10s + 200ms, 300ms, /*received_any=*/false));
  EXPECT_FALSE(w.in_grace(10s + 301ms, 300ms, false));
  EXPECT_FALSE(w.in_grace(10s + 100ms, 300ms, /*received_any=*/true));
}

TEST(HealthWatch, RestartClearsTheCounters) {
  HealthWatch w;
  w.restart(0s);
  w.record(false, false, 7);
  ASSERT_EQ(w.health().timeouts, 1u);
  w.restart(1s);
  EXPECT_TRUE(w.ok());
  EXPECT_EQ(w.health().timeouts, 0u);
  EXPECT_EQ(w.health().bad_frames, 0u);
}
