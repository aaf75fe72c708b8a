// The [power] rules (obms/control/power_monitor.hpp) on made-up times, and
// the supervisor acting on them on the simulated clock (tests/obms/harness.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "obms/control/power_monitor.hpp"
#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;

hal::BatteryState pack(double charge, double current_a = 2.0, double voltage_v = 26.0) {
  hal::BatteryState b;
  b.present = true;
  b.voltage_v = voltage_v;
  b.current_a = current_a;
  b.charge_fraction = charge;
  b.temperature_c = 27.0;
  return b;
}

TEST(PowerMonitor, WarnsOncePerCrossingWithHysteresis) {
  PowerMonitor m(PowerConfig{});  // warning 0.25, critical 0.10, hysteresis 0.02
  common::Duration t{0};
  EXPECT_TRUE(m.update(pack(0.30), t));  // absent -> ok
  EXPECT_EQ(m.status().level, PowerLevel::ok);
  const auto changes = m.status().level_changes;
  EXPECT_TRUE(m.update(pack(0.249), t += 1s));
  EXPECT_EQ(m.status().level, PowerLevel::warning);
  EXPECT_EQ(m.status().previous, PowerLevel::ok);
  // Noise around the threshold: no new crossing until 0.27 is passed.
  for (double c : {0.251, 0.249, 0.26, 0.248, 0.2699}) EXPECT_FALSE(m.update(pack(c), t += 1s)) << c;
  EXPECT_EQ(m.status().level_changes, changes + 1);
  EXPECT_TRUE(m.update(pack(0.271), t += 1s));  // charged: back to ok
  EXPECT_EQ(m.status().level, PowerLevel::ok);
  EXPECT_TRUE(m.update(pack(0.24), t += 1s));  // a second crossing is a second warning
  EXPECT_EQ(m.status().level_changes, changes + 3);
  EXPECT_FALSE(m.status().restricts);
  EXPECT_TRUE(m.update(pack(0.099), t += 1s));
  EXPECT_EQ(m.status().level, PowerLevel::critical);
  EXPECT_TRUE(m.status().restricts);
  EXPECT_FALSE(m.update(pack(0.11), t += 1s));  // within the hysteresis: still critical
  ASSERT_TRUE(m.speed_cap_rad_s());
  EXPECT_EQ(*m.speed_cap_rad_s(), 2.0);
}

TEST(PowerMonitor, EstimatesTheTimeToCriticalFromTheRecentDrain) {
  PowerConfig c;
  c.average_window_s = 60.0;
  PowerMonitor m(c);
  // Drains 0.001 of the charge per second at 2 A: from 0.5 the critical
  // level (0.10) is 0.4 / 0.001 = 400 s away.
  common::Duration t{0};
  double charge = 0.6;
  for (int i = 0; i <= 100; ++i) {
    m.update(pack(charge), t);
    t += 1s;
    charge -= 0.001;
  }
  // The last update was at charge 0.6 - 0.1 = 0.5.
  const auto& s = m.status();
  ASSERT_TRUE(s.remaining_s);
  EXPECT_NEAR(*s.remaining_s, 400.0, 1e-6);
  ASSERT_TRUE(s.drain_per_s);
  EXPECT_NEAR(*s.drain_per_s, 0.001, 1e-9);
  ASSERT_TRUE(s.average_current_a);
  EXPECT_NEAR(*s.average_current_a, 2.0, 1e-12);
}

TEST(PowerMonitor, NoEstimateBeforeTenSecondsOfData) {
  PowerMonitor m(PowerConfig{});
  common::Duration t{0};
  for (int i = 0; i < 5; ++i) m.update(pack(0.5 - 0.001 * i), t += 1s);
  EXPECT_FALSE(m.status().remaining_s);
}

TEST(PowerMonitor, MissingOrImplausibleDataIsAFaultNotAZero) {
  PowerMonitor m(PowerConfig{});
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(m.update(pack(nan), 0s));
  EXPECT_EQ(m.status().level, PowerLevel::fault);
  EXPECT_TRUE(m.status().restricts);
  EXPECT_NE(m.status().reason_view().find("charge none"), std::string_view::npos) << m.status().reason_view();
  m.update(pack(0.5, 2.0, 250.0), 1s);
  EXPECT_EQ(m.status().level, PowerLevel::fault);
  EXPECT_NE(m.status().reason_view().find("voltage 250.00 V implausible"), std::string_view::npos);
  m.update(pack(1.5), 2s);
  EXPECT_EQ(m.status().level, PowerLevel::fault);
  m.update(pack(0.5, 900.0), 3s);
  EXPECT_EQ(m.status().level, PowerLevel::fault);
  EXPECT_TRUE(m.update(pack(0.5), 4s));  // the sensor is back
  EXPECT_EQ(m.status().level, PowerLevel::ok);
}

TEST(PowerMonitor, NoBatteryIsAbsentUnlessRequired) {
  PowerMonitor plain(PowerConfig{});
  EXPECT_FALSE(plain.update(hal::BatteryState{}, 0s));
  EXPECT_EQ(plain.status().level, PowerLevel::absent);
  EXPECT_FALSE(plain.status().restricts);
  PowerConfig c;
  c.required = true;
  PowerMonitor required(c);
  EXPECT_TRUE(required.update(hal::BatteryState{}, 0s));
  EXPECT_EQ(required.status().level, PowerLevel::fault);
}

constexpr std::uint64_t kOperator = 7;

// Teaches a network with two situations (as test_supervisor.cpp does), so
// that autonomous can be entered; leaves the robot in teleop.
void teach(testing::Harness& h, std::uint64_t& seq) {
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, seq++, 0.0, 0.0));
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", true}})["result"]["learning"], true);
  for (int i = 0; i < 40; ++i) {
    const bool close = i % 2 == 0;
    h.robot.next_frame.sonar_range_m[3] = close ? 0.5 : 2.5;
    ASSERT_TRUE(h.drive(kOperator, seq++, close ? 1.0 : 3.0, close ? 3.0 : 1.0));
    h.tick();
  }
  ASSERT_GT(h.learner->units(), 0u);
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", false}})["result"]["learning"], false);
  h.robot.next_frame.sonar_range_m[3] = 2.5;
}

TEST(PowerRules, CriticalLeavesAutonomousForIdleAndRefusesIt) {
  testing::Harness h;
  h.robot.next_frame.battery = pack(0.5);
  std::uint64_t seq = 1;
  teach(h, seq);
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["result"]["mode"], "autonomous");
  h.ticks(5);
  ASSERT_EQ(h.supervisor->mode_name(), "autonomous");
  EXPECT_NE(h.last().left_rad_s, 0.0);  // the network drives

  h.robot.next_frame.battery = pack(0.09);
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_EQ(h.supervisor->snapshot().mode_reason, ModeReason::battery_critical);
  EXPECT_EQ(h.supervisor->snapshot().power.level, PowerLevel::critical);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.last().right_rad_s, 0.0);

  const auto refused = h.request(kOperator, "set_mode", {{"mode", "autonomous"}});
  EXPECT_EQ(refused["error"]["code"], "battery_low") << refused.dump();
  EXPECT_NE(refused["error"]["message"].get<std::string>().find("below the critical level 10 %"), std::string::npos)
      << refused.dump();
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
}

TEST(PowerRules, TeleopStaysAllowedAtTheReducedSpeedLimit) {
  testing::Harness h;
  h.robot.next_frame.battery = pack(0.05);
  std::uint64_t seq = 1;
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["result"]["mode"], "teleop");
  ASSERT_TRUE(h.drive(kOperator, seq++, 0.0, 0.0));
  h.tick();
  // Full speed asked for with a turn (6 and 3 rad/s): scaled to the cap of
  // 2 rad/s with the ratio kept, once the slew (0.6 rad/s a tick) gets there.
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 6.0, 3.0));
    h.tick();
  }
  EXPECT_EQ(h.supervisor->mode_name(), "teleop");
  EXPECT_NEAR(h.last().left_rad_s, 2.0, 1e-9);
  EXPECT_NEAR(h.last().right_rad_s, 1.0, 1e-9);
  // Charged (a swap): the cap is lifted and the limit is [safety]'s again.
  h.robot.next_frame.battery = pack(0.9);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 6.0, 3.0));
    h.tick();
  }
  EXPECT_NEAR(h.last().left_rad_s, 6.0, 1e-9);
}

TEST(PowerRules, RulesOffShowTheLevelButNeverAct) {
  Config c;
  c.power.enabled = false;
  testing::Harness h(c);
  h.robot.next_frame.battery = pack(0.05);
  h.tick();
  EXPECT_EQ(h.supervisor->snapshot().power.level, PowerLevel::critical);
  EXPECT_FALSE(h.supervisor->snapshot().power.restricts);
}

}  // namespace
}  // namespace obms
