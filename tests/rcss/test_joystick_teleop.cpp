// The deadman rule: motion only while the deadman is held by a live press
// that started from neutral.
#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/rcss/teleop_test_config.hpp"
#include "rcss/joystick_teleop.hpp"

namespace {

using rcss::JoystickBinding;
using rcss::JoystickReader;
using rcss::JoystickState;
using rcss::JoystickTeleop;

js_event ev(std::uint8_t type, std::uint8_t number, std::int16_t value) {
  js_event e{};
  e.type = type;
  e.number = number;
  e.value = value;
  return e;
}

struct GateFixture : ::testing::Test {
  JoystickState js;
  JoystickTeleop teleop{JoystickBinding{}, rcss::test::teleop_test_config()};
  void apply(const js_event& e) { JoystickReader::apply(js, e); }
  rcss::WheelCommand now() { return teleop.update(js); }
};

TEST(StickFromJoystick, DefaultBindingInvertsSoUpIsForwardAndLeftIsCcw) {
  JoystickState js;
  JoystickReader::apply(js, ev(JS_EVENT_AXIS, 1, -32767));  // stick up
  JoystickReader::apply(js, ev(JS_EVENT_AXIS, 0, -32767));  // stick left
  JoystickReader::apply(js, ev(JS_EVENT_BUTTON, 4, 1));
  const auto s = rcss::stick_from_joystick(js, JoystickBinding{});
  EXPECT_DOUBLE_EQ(s.linear, 1.0);
  EXPECT_DOUBLE_EQ(s.angular, 1.0);
  EXPECT_TRUE(s.deadman);
}

TEST_F(GateFixture, PushedStickWithoutDeadmanGivesZero) {
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_TRUE(now().is_zero());
}

TEST_F(GateFixture, DeadmanFromNeutralThenPushMoves) {
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  EXPECT_TRUE(now().is_zero());  // neutral stick: armed, zero command
  EXPECT_TRUE(teleop.armed());
  apply(ev(JS_EVENT_AXIS, 1, -32767));  // full forward: 0.5 m/s = 6.25 rad/s
  const auto w = now();
  EXPECT_DOUBLE_EQ(w.left_rad_s, 6.25);
  EXPECT_DOUBLE_EQ(w.right_rad_s, 6.25);
}

TEST_F(GateFixture, DeadmanReleaseGivesZeroAtOnce) {
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  (void)now();
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  ASSERT_FALSE(now().is_zero());
  apply(ev(JS_EVENT_BUTTON, 4, 0));
  EXPECT_TRUE(now().is_zero());
  EXPECT_FALSE(teleop.armed());
}

TEST_F(GateFixture, PressWithStickPushedWaitsForNeutral) {
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  EXPECT_TRUE(now().is_zero());
  EXPECT_FALSE(teleop.armed());
  apply(ev(JS_EVENT_AXIS, 1, 0));
  EXPECT_TRUE(now().is_zero());
  EXPECT_TRUE(teleop.armed());
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_FALSE(now().is_zero());
}

TEST_F(GateFixture, DeadmanHeldAtOpenNeedsReleaseAndPress) {
  apply(ev(JS_EVENT_BUTTON | JS_EVENT_INIT, 4, 1));
  apply(ev(JS_EVENT_AXIS | JS_EVENT_INIT, 1, 0));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, 0));
  apply(ev(JS_EVENT_BUTTON, 4, 0));
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  (void)now();
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_FALSE(now().is_zero());
}

TEST_F(GateFixture, FreshPressRequiredAfterALostLink) {
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  (void)now();
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  ASSERT_FALSE(now().is_zero());
  teleop.require_fresh_press();
  // Still held and pushed, even back to neutral: nothing until a new press.
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, 0));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, 0));
  apply(ev(JS_EVENT_BUTTON, 4, 0));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_BUTTON, 4, 1));
  EXPECT_TRUE(now().is_zero());
  apply(ev(JS_EVENT_AXIS, 1, -32767));
  EXPECT_FALSE(now().is_zero());
}

}  // namespace

namespace {

TEST(JoystickTeleopOrder, PressThenPushInOneReadArmsWhenObservedPerEvent) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  common::UniqueFd write_end(fds[1]);
  rcss::JoystickReader reader{common::UniqueFd(fds[0]), "pipe"};
  const js_event press = ev(JS_EVENT_BUTTON, 4, 1);
  const js_event push = ev(JS_EVENT_AXIS, 1, -32767);
  ASSERT_EQ(::write(write_end.get(), &press, sizeof press), static_cast<ssize_t>(sizeof press));
  ASSERT_EQ(::write(write_end.get(), &push, sizeof push), static_cast<ssize_t>(sizeof push));
  JoystickTeleop per_event{JoystickBinding{}, rcss::test::teleop_test_config()};
  auto observe = [&](const JoystickState& s) { per_event.observe(s); };
  ASSERT_EQ(reader.read_available(observe), rcss::JoystickStatus::ok);
  // The press came from neutral, then the push: moving.
  EXPECT_DOUBLE_EQ(per_event.update(reader.state()).left_rad_s, 6.25);
  // Seeing only the final state (pressed and pushed at once) does not arm.
  JoystickTeleop final_only{JoystickBinding{}, rcss::test::teleop_test_config()};
  EXPECT_TRUE(final_only.update(reader.state()).is_zero());
}

}  // namespace
