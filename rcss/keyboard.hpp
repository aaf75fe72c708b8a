#pragma once
// Keyboard teleoperation in a terminal. A terminal reports key presses, never
// releases, so the keyboard sets a velocity that stays until changed: each
// press of up/W (down/S) adds (removes) one linear step, left/A (right/D) one
// angular step, space stops, q quits. The decoder turns the raw bytes of a
// terminal in raw mode into keys, including the escape sequences of the
// arrow keys (ESC [ A ... and the application-mode ESC O A ...), also when a
// sequence arrives split across reads. Pure logic, no I/O.

#include <cstdint>
#include <optional>

#include "rcss/teleop_mapping.hpp"

namespace rcss {

/// What a key press means to the drive loop.
enum class Key : std::uint8_t {
  forward,      ///< up arrow, w, W
  backward,     ///< down arrow, s, S
  left,         ///< left arrow, a, A
  right,        ///< right arrow, d, D
  stop,         ///< space
  quit,         ///< q, Q, Ctrl-C, Ctrl-D (the terminal sends bytes, not signals, in raw mode)
  other,        ///< any other key or sequence
};

/// Raw terminal bytes to keys.
class KeyDecoder {
 public:
  /// Feeds one byte; returns a key when the byte completes one.
  [[nodiscard]] std::optional<Key> feed(unsigned char byte) noexcept;
  /// True while inside an escape sequence.
  [[nodiscard]] bool in_sequence() const noexcept { return state_ != State::ground; }
  /// Ends a lone ESC (no sequence followed within the caller's timeout).
  [[nodiscard]] std::optional<Key> flush() noexcept;

 private:
  enum class State : std::uint8_t { ground, escape, sequence };
  State state_ = State::ground;
  bool has_parameters_ = false;
};

/// The keyboard's velocity levels, as fractions of the limits.
class KeyboardTeleop {
 public:
  /// `linear_step` and `angular_step` are fractions of the mapping's limits per press.
  KeyboardTeleop(const TeleopConfig& config, double linear_step, double angular_step) noexcept
      : mapping_(config), linear_step_(linear_step), angular_step_(angular_step) {}

  /// Applies a key; returns false for Key::quit.
  bool apply(Key key) noexcept;
  /// Sets both levels to zero.
  void stop() noexcept { linear_ = 0.0; angular_ = 0.0; }
  /// The body velocity the levels ask for.
  [[nodiscard]] Twist twist() const noexcept;
  /// The wheel command for the current levels (wheel limit applied).
  [[nodiscard]] WheelCommand command() const noexcept { return mapping_.to_wheels(twist()); }
  /// Linear level in [-1, 1].
  [[nodiscard]] double linear_level() const noexcept { return linear_; }
  /// Angular level in [-1, 1].
  [[nodiscard]] double angular_level() const noexcept { return angular_; }

 private:
  TeleopMapping mapping_;
  double linear_step_;
  double angular_step_;
  double linear_ = 0.0;
  double angular_ = 0.0;
};

}  // namespace rcss
