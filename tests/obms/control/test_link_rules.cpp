// obms/control/transit_delay: the late-command rule of issue 15 on plain
// values (no clock, no sockets). Times are [ms]; received times are our
// clock, sent times the client's, with an arbitrary offset between them.
#include <gtest/gtest.h>

#include <algorithm>

#include "obms/config.hpp"
#include "obms/control/holder_liveness.hpp"
#include "obms/control/transit_delay.hpp"

namespace obms {
namespace {

common::Duration at_ms(double ms) { return common::from_seconds(ms / 1000.0); }

TEST(TransitDelay, TheFirstStampedMessageIsTheBaseline) {
  TransitDelay d;
  // Clocks 5 s apart: only differences of offsets matter.
  EXPECT_DOUBLE_EQ(d.observe(1000.0, at_ms(6000.0)), 0.0);
  EXPECT_DOUBLE_EQ(d.observe(1050.0, at_ms(6050.0)), 0.0);
}

TEST(TransitDelay, AMessageHeldUpIsAsLateAsTheHoldUp) {
  TransitDelay d;
  EXPECT_DOUBLE_EQ(d.observe(0.0, at_ms(10.0)), 0.0);   // a 10 ms trip (offset 10)
  EXPECT_DOUBLE_EQ(d.observe(50.0, at_ms(60.0)), 0.0);  // the same trip again
  // Sent at 100, held 400 ms: offset 410. The baseline rose by 1e-3 x 450 ms
  // of our clock since the last message: 10.45 ms; 410 - 10.45 = 399.55 ms.
  EXPECT_NEAR(d.observe(100.0, at_ms(510.0)), 0.39955, 1e-9);
  // The next message made the trip in 10 ms again: on time.
  EXPECT_NEAR(d.observe(520.0, at_ms(530.0)), 0.0, 1e-9);
}

TEST(TransitDelay, AFasterTripLowersTheBaseline) {
  TransitDelay d;
  EXPECT_DOUBLE_EQ(d.observe(0.0, at_ms(100.0)), 0.0);   // the first trip was slow (offset 100)
  EXPECT_DOUBLE_EQ(d.observe(10.0, at_ms(20.0)), 0.0);   // offset 10: the new baseline
  // Offset 110 against the baseline 10 risen by 1e-3 x 110 ms: 99.89 ms late.
  EXPECT_NEAR(d.observe(20.0, at_ms(130.0)), 0.09989, 1e-9);
}

TEST(TransitDelay, ClockDriftDoesNotAgeCommandsOverHours) {
  // The client's clock runs 100 ppm slow: each offset is 0.1 ms per second
  // larger than the last. Three hours of 20 Hz commands stay on time.
  TransitDelay d;
  double worst_s = 0.0;
  for (int i = 0; i < 3 * 3600 * 20; ++i) {
    const double ours_ms = 50.0 * i;
    worst_s = std::max(worst_s, d.observe(ours_ms * (1.0 - 1e-4), at_ms(ours_ms + 5.0)));
  }
  EXPECT_LT(worst_s, 0.001);
}

// [control] max_command_age_s: read by the strict reader, range-checked.
TEST(LinkConfig, MaxCommandAgeIsReadAndChecked) {
  EXPECT_DOUBLE_EQ(Config{}.control.max_command_age_s, 0.3);
  auto c = parse_config("[control]\nmax_command_age_s = 0.25\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_DOUBLE_EQ(c->control.max_command_age_s, 0.25);
  EXPECT_TRUE(validate(*c));
  c->control.max_command_age_s = -1.0;
  auto bad = validate(*c);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("control.max_command_age_s"), std::string::npos) << bad.error().message;
  auto typo = parse_config("[control]\nmax_command_age = 0.25\n", "obms.toml");
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("max_command_age"), std::string::npos) << typo.error().message;
}

TEST(HolderLiveness, SilentOnlyOnceTheTimeoutPassedSinceTheLastBytes) {
  const HolderLiveness rule(3.0);
  ASSERT_TRUE(rule.enabled());
  EXPECT_EQ(rule.silent_at(at_ms(1000.0)), at_ms(4000.0));
  EXPECT_FALSE(rule.silent(at_ms(1000.0), at_ms(3999.0)));
  EXPECT_TRUE(rule.silent(at_ms(1000.0), at_ms(4000.0)));
  // Off: a holder is never silent.
  const HolderLiveness off(0.0);
  EXPECT_FALSE(off.enabled());
  EXPECT_FALSE(off.silent(at_ms(0.0), at_ms(1e9)));
}

TEST(LinkConfig, HolderSilenceTimeoutIsReadAndChecked) {
  EXPECT_DOUBLE_EQ(Config{}.control.holder_silence_timeout_s, 3.0);
  auto c = parse_config("[control]\nholder_silence_timeout_s = 0\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_DOUBLE_EQ(c->control.holder_silence_timeout_s, 0.0);
  EXPECT_TRUE(validate(*c));
  c->control.holder_silence_timeout_s = 0.1;  // the heartbeat would have to run at 30 Hz
  auto bad = validate(*c);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("control.holder_silence_timeout_s"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace obms
