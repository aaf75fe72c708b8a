#include "rcss/keyboard.hpp"

#include <algorithm>
#include <cmath>

namespace rcss {
namespace {

constexpr unsigned char kEscape = 0x1b;
constexpr unsigned char kCtrlC = 0x03;
constexpr unsigned char kCtrlD = 0x04;

std::optional<Key> plain_key(unsigned char byte) noexcept {
  switch (byte) {
    case 'w': case 'W': return Key::forward;
    case 's': case 'S': return Key::backward;
    case 'a': case 'A': return Key::left;
    case 'd': case 'D': return Key::right;
    case ' ': return Key::stop;
    case 'q': case 'Q': case kCtrlC: case kCtrlD: return Key::quit;
    default: return Key::other;
  }
}

// Keeps a level on the step grid, so ten presses up and ten down land on
// exactly zero instead of a rounding residue that would keep the robot creeping.
double step_level(double level, double step, int direction) noexcept {
  const double steps = std::round(level / step) + direction;
  const double max_steps = std::floor(1.0 / step + 1e-9);
  return std::clamp(steps, -max_steps, max_steps) * step;
}

}  // namespace

std::optional<Key> KeyDecoder::feed(unsigned char byte) noexcept {
  switch (state_) {
    case State::ground:
      if (byte == kEscape) {
        state_ = State::escape;
        return std::nullopt;
      }
      return plain_key(byte);
    case State::escape:
      if (byte == '[' || byte == 'O') {
        state_ = State::sequence;
        has_parameters_ = false;
        return std::nullopt;
      }
      state_ = State::ground;
      // ESC followed by a normal key (Alt+key): the key itself matters most
      // when it is space or quit, so pass it through.
      if (byte == kEscape) {
        state_ = State::escape;
        return Key::other;
      }
      return plain_key(byte);
    case State::sequence:
      if (byte >= 0x30 && byte <= 0x3f) {  // parameter bytes (digits, ';')
        has_parameters_ = true;
        return std::nullopt;
      }
      if (byte >= 0x20 && byte <= 0x2f) return std::nullopt;  // intermediate bytes
      state_ = State::ground;
      if (!has_parameters_) {
        switch (byte) {
          case 'A': return Key::forward;
          case 'B': return Key::backward;
          case 'C': return Key::right;
          case 'D': return Key::left;
          default: break;
        }
      }
      return Key::other;
  }
  return Key::other;
}

std::optional<Key> KeyDecoder::flush() noexcept {
  if (state_ == State::ground) return std::nullopt;
  state_ = State::ground;
  return Key::other;
}

bool KeyboardTeleop::apply(Key key) noexcept {
  switch (key) {
    case Key::forward: linear_ = step_level(linear_, linear_step_, +1); break;
    case Key::backward: linear_ = step_level(linear_, linear_step_, -1); break;
    case Key::left: angular_ = step_level(angular_, angular_step_, +1); break;
    case Key::right: angular_ = step_level(angular_, angular_step_, -1); break;
    case Key::stop: stop(); break;
    case Key::quit: stop(); return false;
    case Key::other: break;
  }
  return true;
}

Twist KeyboardTeleop::twist() const noexcept {
  const auto& limits = mapping_.config().limits;
  return Twist{linear_ * limits.max_linear_m_s, angular_ * limits.max_angular_rad_s};
}

}  // namespace rcss
