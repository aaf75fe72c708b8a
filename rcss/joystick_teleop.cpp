#include "rcss/joystick_teleop.hpp"

#include <string>

namespace rcss {

StickState stick_from_joystick(const JoystickState& state, const JoystickBinding& b) noexcept {
  StickState s;
  s.linear = state.axis_normalised(b.linear_axis) * (b.invert_linear ? -1.0 : 1.0);
  s.angular = state.axis_normalised(b.angular_axis) * (b.invert_angular ? -1.0 : 1.0);
  s.deadman = state.button_held_live(b.deadman_button);
  return s;
}

common::Result<void> validate(const EvdevBinding& b) {
  if (b.linear_axis >= ABS_CNT) {
    return common::fail("config", "evdev linear_axis " + std::to_string(b.linear_axis) + " is not an ABS_* code (0.." +
                                      std::to_string(ABS_MAX) + ")");
  }
  if (b.angular_axis >= ABS_CNT) {
    return common::fail("config", "evdev angular_axis " + std::to_string(b.angular_axis) +
                                      " is not an ABS_* code (0.." + std::to_string(ABS_MAX) + ")");
  }
  if (b.linear_axis == b.angular_axis) {
    return common::fail("config", "evdev angular_axis " + std::to_string(b.angular_axis) + ": must differ from linear_axis");
  }
  if (b.deadman_button >= KEY_CNT) {
    return common::fail("config", "evdev deadman_button " + std::to_string(b.deadman_button) +
                                      " is not a BTN_*/KEY_* code (0.." + std::to_string(KEY_MAX) + ")");
  }
  return {};
}

StickState stick_from_evdev(const EvdevState& state, const EvdevBinding& b) noexcept {
  StickState s;
  s.linear = state.axis_normalised(b.linear_axis) * (b.invert_linear ? -1.0 : 1.0);
  s.angular = state.axis_normalised(b.angular_axis) * (b.invert_angular ? -1.0 : 1.0);
  // Out of sync the button's real state is unknown: no deadman.
  s.deadman = state.in_sync && state.button_held_live(b.deadman_button);
  return s;
}

void EvdevTeleop::observe(const EvdevState& state) noexcept {
  if (!state.in_sync) gate_.require_fresh_press();
  const StickState stick = stick_from_evdev(state, binding_);
  (void)gate_.update(stick.deadman, mapping_.is_neutral(stick));
}

WheelCommand EvdevTeleop::update(const EvdevState& state) noexcept {
  if (!state.in_sync) gate_.require_fresh_press();
  StickState stick = stick_from_evdev(state, binding_);
  stick.deadman = gate_.update(stick.deadman, mapping_.is_neutral(stick));
  return mapping_.map(stick);
}

bool DeadmanGate::update(bool deadman_held, bool stick_neutral) noexcept {
  if (!deadman_held) {
    armed_ = false;
    need_release_ = false;
    return false;
  }
  // Held: arm only from neutral, and never on a press that predates
  // require_fresh_press().
  if (!armed_ && !need_release_ && stick_neutral) armed_ = true;
  return armed_;
}

void DeadmanGate::require_fresh_press() noexcept {
  armed_ = false;
  need_release_ = true;
}

void JoystickTeleop::observe(const JoystickState& state) noexcept {
  const StickState stick = stick_from_joystick(state, binding_);
  (void)gate_.update(stick.deadman, mapping_.is_neutral(stick));
}

WheelCommand JoystickTeleop::update(const JoystickState& state) noexcept {
  StickState stick = stick_from_joystick(state, binding_);
  stick.deadman = gate_.update(stick.deadman, mapping_.is_neutral(stick));
  return mapping_.map(stick);
}

}  // namespace rcss
