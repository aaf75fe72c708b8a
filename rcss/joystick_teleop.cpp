#include "rcss/joystick_teleop.hpp"

namespace rcss {

StickState stick_from_joystick(const JoystickState& state, const JoystickBinding& b) noexcept {
  StickState s;
  s.linear = state.axis_normalised(b.linear_axis) * (b.invert_linear ? -1.0 : 1.0);
  s.angular = state.axis_normalised(b.angular_axis) * (b.invert_angular ? -1.0 : 1.0);
  s.deadman = state.button_held_live(b.deadman_button);
  return s;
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
