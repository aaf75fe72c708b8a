#include "rcss/drive_sources.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace rcss {

SourceStatus JoystickSource::service(common::Duration /*now*/) {
  auto observe = [this](const JoystickState& state) {
    teleop_.observe(state);
    note_presses(state.button, state.button_from_init);
  };
  return reader_.read_available(observe) == JoystickStatus::ok ? SourceStatus::running : SourceStatus::device_lost;
}

WheelCommand JoystickSource::desired(common::Duration /*now*/) { return teleop_.update(reader_.state()); }

std::string JoystickSource::loss_reason() const {
  return "joystick " + reader_.name() + " lost: " + reader_.loss_reason();
}

SourceStatus EvdevSource::service(common::Duration /*now*/) {
  auto observe = [this](const EvdevState& state) {
    teleop_.observe(state);
    note_presses(state.button, state.button_from_init);
  };
  return reader_.read_available(observe) == JoystickStatus::ok ? SourceStatus::running : SourceStatus::device_lost;
}

std::string EvdevSource::loss_reason() const {
  return "evdev joystick " + reader_.name() + " lost: " + reader_.loss_reason();
}

// A button counts as pressed when it goes down live; one held since the
// device opened (from_init) is not a press.
template <std::size_t N>
static void note_presses_into(const std::array<bool, N>& button, const std::array<bool, N>& from_init,
                              std::vector<bool>& live, std::array<std::size_t, 64>& presses,
                              std::size_t& count) noexcept {
  for (std::size_t i = 0; i < N; ++i) {
    const bool now = button[i] && !from_init[i];
    if (now && !live[i] && count < presses.size()) presses[count++] = i;
    live[i] = now;
  }
}

void JoystickSource::note_presses(const std::array<bool, kMaxJoystickButtons>& button,
                                  const std::array<bool, kMaxJoystickButtons>& from_init) noexcept {
  note_presses_into(button, from_init, live_, presses_, press_count_);
}

void EvdevSource::note_presses(const std::array<bool, KEY_CNT>& button,
                               const std::array<bool, KEY_CNT>& from_init) noexcept {
  note_presses_into(button, from_init, live_, presses_, press_count_);
}

std::vector<std::size_t> JoystickSource::take_presses() {
  std::vector<std::size_t> out(presses_.begin(), presses_.begin() + static_cast<std::ptrdiff_t>(press_count_));
  press_count_ = 0;
  return out;
}

std::vector<std::size_t> EvdevSource::take_presses() {
  std::vector<std::size_t> out(presses_.begin(), presses_.begin() + static_cast<std::ptrdiff_t>(press_count_));
  press_count_ = 0;
  return out;
}

JoystickApi choose_joystick_api(const std::string& path, std::optional<JoystickApi> forced) {
  if (forced) return *forced;
  const std::size_t slash = path.find_last_of('/');
  const std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  auto numbered = [&](const char* prefix) {
    const std::size_t n = std::strlen(prefix);
    if (base.size() <= n || base.compare(0, n, prefix) != 0) return false;
    return std::all_of(base.begin() + static_cast<std::ptrdiff_t>(n), base.end(),
                       [](char c) { return c >= '0' && c <= '9'; });
  };
  if (numbered("event")) return JoystickApi::evdev;
  if (numbered("js")) return JoystickApi::js;
  // By-id/by-path links (…-event-joystick) and other names: ask the node.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode)) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd >= 0) {
      const bool evdev = EvdevReader::is_evdev(fd);
      ::close(fd);
      if (evdev) return JoystickApi::evdev;
    }
  }
  return JoystickApi::js;
}

std::unique_ptr<KeyboardSource> KeyboardSource::open(std::unique_ptr<RawTerminal> term, std::FILE* out,
                                                     const TeleopConfig& config, const KeyboardSettings& keys) {
  std::unique_ptr<KeyboardSource> source(new KeyboardSource(std::move(term), out, config, keys));
  std::fputs("rcss drive: arrows or WASD change speed, space stops, q quits\n", out);
  std::fflush(out);
  return source;
}

KeyboardSource::KeyboardSource(std::unique_ptr<RawTerminal> term, std::FILE* out, const TeleopConfig& config,
                               const KeyboardSettings& keys) noexcept
    : term_(std::move(term)), out_(out), keys_(config, keys.linear_step, keys.angular_step) {}

KeyboardSource::~KeyboardSource() {
  std::fputs("\r\n", out_);
  std::fflush(out_);
}

SourceStatus KeyboardSource::service(common::Duration now) {
  if (quit_) return SourceStatus::done;
  pollfd p{term_->fd(), POLLIN, 0};
  if (::poll(&p, 1, 0) > 0) {
    std::array<unsigned char, 64> bytes{};
    const ssize_t n = ::read(term_->fd(), bytes.data(), bytes.size());
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) return SourceStatus::device_lost;
    for (ssize_t i = 0; i < n; ++i) {
      if (auto key = decoder_.feed(bytes[static_cast<std::size_t>(i)])) {
        if (!keys_.apply(*key)) quit_ = true;
      }
    }
    if (n > 0) last_byte_ = now;
  } else if (decoder_.in_sequence() && now - last_byte_ > std::chrono::milliseconds(50)) {
    (void)decoder_.flush();  // a lone ESC: not an arrow
  }
  return quit_ ? SourceStatus::done : SourceStatus::running;
}

void KeyboardSource::show(const WheelCommand& sent) {
  const Twist t = keys_.twist();
  std::fprintf(out_, "\r\x1b[Klinear %+.2f m/s  angular %+.2f rad/s  wheels L %+.2f R %+.2f rad/s", t.linear_m_s,
               t.angular_rad_s, sent.left_rad_s, sent.right_rad_s);
  std::fflush(out_);
}

void KeyboardSource::before_suspend() {
  std::fputs("\r\n[suspended: robot stopped]\r\n", out_);
  std::fflush(out_);
  term_->restore();
}

void KeyboardSource::after_resume() {
  term_->reapply();
  std::fputs("[resumed: speed reset to zero]\r\n", out_);
  std::fflush(out_);
}

}  // namespace rcss
