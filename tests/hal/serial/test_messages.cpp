// Message payload layouts, scaling, saturation and rejection of bad payloads.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "hal/serial/mcm.hpp"
#include "hal/serial/messages.hpp"
#include "hal/serial/scm.hpp"

using namespace hal::serial;

TEST(Messages, WheelVelocityIsMilliRadPerSecondAndSaturates) {
  auto v = parse_wheel_velocity(pack(WheelVelocity{1.2345, -40.0}));
  ASSERT_TRUE(v);
  EXPECT_NEAR(v->left_rad_s, 1.235, 1e-9);   // rounded to 1 mrad/s
  EXPECT_NEAR(v->right_rad_s, -32.768, 1e-9);  // int16 minimum
}

TEST(Messages, NanSetpointBecomesZero) {
  auto v = parse_wheel_velocity(pack(WheelVelocity{std::numeric_limits<double>::quiet_NaN(), 1.0}));
  ASSERT_TRUE(v);
  EXPECT_EQ(v->left_rad_s, 0.0);
}

TEST(Messages, EncoderFeedbackRoundTrips) {
  EncoderFeedback fb;
  fb.board_time_ms = 123456;
  fb.ticks = {-5, 2147483647};
  fb.speed_rad_s = {0.5, -7.25};
  auto got = parse_encoder_feedback(pack(fb));
  ASSERT_TRUE(got);
  EXPECT_EQ(got->board_time_ms, 123456U);
  EXPECT_EQ(got->ticks[0], -5);
  EXPECT_EQ(got->ticks[1], 2147483647);
  EXPECT_NEAR(got->speed_rad_s[1], -7.25, 1e-9);
}

TEST(Messages, SonarRangesCheckCountAgainstLength) {
  SonarRanges s;
  s.count = 3;
  s.range_mm = {100, kNoEcho, 2999};
  Frame f = pack(s);
  auto got = parse_sonar_ranges(f);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->range_mm[1], kNoEcho);
  f.payload[0] = 4;  // count no longer matches the length
  EXPECT_FALSE(parse_sonar_ranges(f));
}

TEST(Messages, AttitudeIsCentiDegreesInTheHalfOpenCircle) {
  auto a = parse_attitude(pack(Attitude{-180.0, 12.34}));
  ASSERT_TRUE(a);
  EXPECT_NEAR(a->compass_heading_deg, 180.0, 1e-9);
  EXPECT_NEAR(a->caster_angle_deg, 12.34, 1e-9);
  Frame f = pack(Attitude{0.0, 0.0});
  le::put_i16(&f.payload[0], 18001);
  EXPECT_FALSE(parse_attitude(f));
}

TEST(Messages, PidGainsAreTenThousandths) {
  auto g = parse_pid_gains(pack(PidGains{1, 0.8, 2.5, 0.0123}));
  ASSERT_TRUE(g);
  EXPECT_EQ(g->wheel, 1);
  EXPECT_NEAR(g->kp, 0.8, 1e-9);
  EXPECT_NEAR(g->ki, 2.5, 1e-9);
  EXPECT_NEAR(g->kd, 0.0123, 1e-9);
}

TEST(Messages, I2cTransferAndResultCheckLengths) {
  I2cTransfer t;
  t.tag = 9;
  t.address = 0x70;
  t.write_len = 2;
  t.read_len = 4;
  t.data[0] = 0x00;
  t.data[1] = 0x51;
  auto got = parse_i2c_transfer(pack(t));
  ASSERT_TRUE(got);
  EXPECT_EQ(got->data[1], 0x51);
  Frame f = pack(t);
  f.payload[1] = 0x80;  // not a 7-bit address
  EXPECT_FALSE(parse_i2c_transfer(f));
  I2cResult r;
  r.tag = 9;
  r.read_len = 2;
  r.data = {1, 2};
  auto rr = parse_i2c_result(pack(r));
  ASSERT_TRUE(rr);
  EXPECT_EQ(rr->data[1], 2);
}

TEST(Messages, HelloReplyRejectsUnknownBoardKind) {
  Frame f = pack(HelloReply{1, BoardKind::scm, 1, 0});
  EXPECT_TRUE(parse_hello_reply(f));
  f.payload[1] = 9;
  EXPECT_FALSE(parse_hello_reply(f));
}

TEST(McmState, UnwrapsTheBoardCounterAcrossInt32Overflow) {
  McmState s;
  EncoderFeedback fb;
  fb.ticks = {2147483600, -10};
  s.on_frame(pack(fb), std::chrono::milliseconds(0));
  fb.ticks = {-2147483596, -20};  // +100 ticks through the wrap, -10
  s.on_frame(pack(fb), std::chrono::milliseconds(20));
  EXPECT_EQ(s.ticks[0], 100);
  EXPECT_EQ(s.ticks[1], -10);
}

TEST(McmState, ReconnectRebasesSoTicksDoNotJump) {
  McmState s;
  EncoderFeedback fb;
  fb.ticks = {1000, 1000};
  s.on_frame(pack(fb), std::chrono::milliseconds(0));
  fb.ticks = {1100, 1100};
  s.on_frame(pack(fb), std::chrono::milliseconds(20));
  s.on_link_up();  // the board rebooted: its counter starts again
  fb.ticks = {5, 5};
  s.on_frame(pack(fb), std::chrono::milliseconds(40));
  fb.ticks = {15, 15};
  s.on_frame(pack(fb), std::chrono::milliseconds(60));
  EXPECT_EQ(s.ticks[0], 110);
}

TEST(McmState, FreshOnlyWithinTheTimeout) {
  McmState s;
  EXPECT_FALSE(s.fresh(std::chrono::milliseconds(0), std::chrono::milliseconds(300)));
  s.on_frame(pack(EncoderFeedback{}), std::chrono::milliseconds(1000));
  EXPECT_TRUE(s.fresh(std::chrono::milliseconds(1300), std::chrono::milliseconds(300)));
  EXPECT_FALSE(s.fresh(std::chrono::milliseconds(1301), std::chrono::milliseconds(300)));
}

TEST(ScmState, KeepsLatestSensorMessages) {
  ScmState s;
  SonarRanges r;
  r.count = 2;
  r.range_mm = {500, 1500};
  s.on_frame(pack(r), std::chrono::milliseconds(5));
  s.on_frame(pack(Attitude{45.0, -3.0}), std::chrono::milliseconds(5));
  s.on_frame(pack(Safety{0x01, kEstopLatched | kEstopByBumper}), std::chrono::milliseconds(5));
  EXPECT_EQ(s.sonars.range_mm[1], 1500);
  EXPECT_NEAR(s.attitude.compass_heading_deg, 45.0, 1e-9);
  EXPECT_EQ(s.safety.bumper_bits, 0x01);
  EXPECT_TRUE(s.fresh(std::chrono::milliseconds(100), std::chrono::milliseconds(300)));
}

TEST(Messages, PowerStatusRoundTripsWithItsUnitsAndMarkers) {
  PowerStatus p;
  p.present = true;
  p.voltage_v = 26.1234;
  p.current_a = -1.237;  // charging
  p.charge_fraction = 0.41237;
  p.temperature_c = 31.456;
  const Frame f = pack(p);
  EXPECT_EQ(f.type, 0x27);
  ASSERT_EQ(f.length, 9);
  // 26123 mV = 0x660B, little-endian.
  EXPECT_EQ(f.payload[0], 0x0B);
  EXPECT_EQ(f.payload[1], 0x66);
  auto back = parse_power_status(f);
  ASSERT_TRUE(back);
  EXPECT_TRUE(back->present);
  EXPECT_NEAR(*back->voltage_v, 26.123, 1e-9);
  EXPECT_NEAR(*back->current_a, -1.24, 1e-9);
  EXPECT_NEAR(*back->charge_fraction, 0.4124, 1e-9);
  EXPECT_NEAR(*back->temperature_c, 31.46, 1e-9);
  // Values the monitor does not have travel as markers and come back as none.
  PowerStatus partial;
  partial.present = true;
  partial.voltage_v = 25.0;
  partial.current_a = std::numeric_limits<double>::quiet_NaN();
  auto q = parse_power_status(pack(partial));
  ASSERT_TRUE(q);
  EXPECT_TRUE(q->voltage_v);
  EXPECT_FALSE(q->current_a);
  EXPECT_FALSE(q->charge_fraction);
  EXPECT_FALSE(q->temperature_c);
}

TEST(Messages, PowerStatusWithACorruptChargeOrFlagsIsRejected) {
  PowerStatus p;
  p.present = true;
  p.charge_fraction = 0.5;
  Frame f = pack(p);
  f.payload[4] = 0x11;  // 10001 / 1e4 > 1
  f.payload[5] = 0x27;
  EXPECT_FALSE(parse_power_status(f));
  Frame g = pack(p);
  g.payload[8] = 0x02;  // reserved flag bit
  EXPECT_FALSE(parse_power_status(g));
  Frame h = pack(p);
  h.length = 8;
  EXPECT_FALSE(parse_power_status(h));
}
