#pragma once
// From raw joystick state to a StickState the TeleopMapping accepts: which
// axes and button mean what (JoystickBinding), and the deadman rule
// (DeadmanGate): motion is allowed only while the deadman button is held by
// a deliberate, live press that started with the stick in neutral. A button
// already held when the device opened (JS_EVENT_INIT), a press made with the
// stick pushed, or a press left over from before a lost link all give zero
// until the operator releases, centres the stick and presses again.

#include <cstdint>

#include "rcss/evdev.hpp"
#include "rcss/joystick.hpp"
#include "rcss/teleop_mapping.hpp"

namespace rcss {

/// Which joystick controls mean what. Defaults fit a common gamepad on the
/// Linux joystick driver (left stick: axis 0 left/right, axis 1 up/down,
/// both negative towards up and left; button 4 = left shoulder).
struct JoystickBinding {
  std::uint8_t linear_axis = 1;      ///< axis giving forward/backward
  std::uint8_t angular_axis = 0;     ///< axis giving the turn
  bool invert_linear = true;         ///< stick up reads negative: invert so up = forward
  bool invert_angular = true;        ///< stick left reads negative: invert so left = CCW
  std::uint8_t deadman_button = 4;   ///< must be held for motion
};

/// Which reader a joystick path needs: the js API (/dev/input/jsN) or evdev
/// (/dev/input/eventN).
enum class JoystickApi : std::uint8_t { js, evdev };

/// Which evdev controls mean what, by event code (linux/input-event-codes.h).
/// Defaults fit a common gamepad: left stick ABS_X (0) / ABS_Y (1), both
/// negative towards up and left; BTN_TL (310) = left shoulder.
struct EvdevBinding {
  std::uint16_t linear_axis = ABS_Y;       ///< ABS_* code giving forward/backward
  std::uint16_t angular_axis = ABS_X;      ///< ABS_* code giving the turn
  bool invert_linear = true;               ///< up reads negative: invert so up = forward
  bool invert_angular = true;              ///< left reads negative: invert so left = CCW
  std::uint16_t deadman_button = BTN_TL;   ///< BTN_*/KEY_* code that must be held for motion
};

/// Checks the codes (axes below ABS_CNT and distinct, button below KEY_CNT);
/// the error names the field and value.
[[nodiscard]] common::Result<void> validate(const EvdevBinding& binding);

/// Reads the bound controls out of an evdev state. `deadman` is true only for
/// a live press while the state is in sync (not after SYN_DROPPED).
[[nodiscard]] StickState stick_from_evdev(const EvdevState& state, const EvdevBinding& binding) noexcept;

/// Reads the bound controls out of a joystick state. `deadman` is true only
/// for a live press (see JoystickState::button_held_live).
[[nodiscard]] StickState stick_from_joystick(const JoystickState& state,
                                             const JoystickBinding& binding) noexcept;

/// The deadman rule above, as a tiny state machine.
class DeadmanGate {
 public:
  /// Feeds the current deadman button and whether the stick is neutral;
  /// returns true when motion is allowed now.
  bool update(bool deadman_held, bool stick_neutral) noexcept;
  /// Forgets any press: motion needs a release, neutral stick and a fresh
  /// press (after a lost link, a mode change, a stop from the daemon).
  void require_fresh_press() noexcept;
  /// True while motion is allowed.
  [[nodiscard]] bool armed() const noexcept { return armed_; }

 private:
  bool armed_ = false;
  bool need_release_ = false;
};

/// Joystick state to wheel command: binding, deadman gate, then mapping.
class JoystickTeleop {
 public:
  JoystickTeleop(const JoystickBinding& binding, const TeleopConfig& config) noexcept
      : binding_(binding), mapping_(config) {}

  /// Feeds one joystick state to the deadman gate (call it after every
  /// event, see JoystickReader::read_available(on_event)).
  void observe(const JoystickState& state) noexcept;
  /// observe(state), then the wheel command for it (zero when the gate is
  /// closed). Never allocates or throws.
  [[nodiscard]] WheelCommand update(const JoystickState& state) noexcept;
  /// See DeadmanGate::require_fresh_press().
  void require_fresh_press() noexcept { gate_.require_fresh_press(); }
  /// True while motion is allowed.
  [[nodiscard]] bool armed() const noexcept { return gate_.armed(); }
  /// The mapping in use.
  [[nodiscard]] const TeleopMapping& mapping() const noexcept { return mapping_; }

 private:
  JoystickBinding binding_;
  TeleopMapping mapping_;
  DeadmanGate gate_;
};

/// evdev state to wheel command: binding, the same deadman gate, mapping.
class EvdevTeleop {
 public:
  EvdevTeleop(const EvdevBinding& binding, const TeleopConfig& config) noexcept
      : binding_(binding), mapping_(config) {}

  /// Feeds one frame's state to the deadman gate (call it after every frame,
  /// see EvdevReader::read_available(on_frame)). A frame out of sync
  /// (SYN_DROPPED) also requires a fresh press.
  void observe(const EvdevState& state) noexcept;
  /// observe(state), then the wheel command for it (zero when the gate is
  /// closed or the state is out of sync). Never allocates or throws.
  [[nodiscard]] WheelCommand update(const EvdevState& state) noexcept;
  /// See DeadmanGate::require_fresh_press().
  void require_fresh_press() noexcept { gate_.require_fresh_press(); }
  /// True while motion is allowed.
  [[nodiscard]] bool armed() const noexcept { return gate_.armed(); }

 private:
  EvdevBinding binding_;
  TeleopMapping mapping_;
  DeadmanGate gate_;
};

}  // namespace rcss
