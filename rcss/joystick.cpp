#include "rcss/joystick.hpp"
#include "rcss/record_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace rcss {

double JoystickState::axis_normalised(std::size_t index) const noexcept {
  if (index >= axis.size()) return 0.0;
  const double v = static_cast<double>(axis[index]) / kJoystickAxisMax;
  // -32768 is a legal raw value; clamp so callers always see [-1, 1].
  return v < -1.0 ? -1.0 : v;
}

bool JoystickState::button_held_live(std::size_t index) const noexcept {
  return index < button.size() && button[index] && !button_from_init[index];
}

JoystickReader::JoystickReader(common::UniqueFd fd, std::string name)
    : fd_(std::move(fd)), name_(std::move(name)) {
  if (fd_.valid()) {
    const int flags = ::fcntl(fd_.get(), F_GETFL);
    if (flags >= 0) ::fcntl(fd_.get(), F_SETFL, flags | O_NONBLOCK);
  }
}

common::Result<JoystickReader> JoystickReader::open(const std::string& path) {
  // Blocking open on purpose: for a FIFO it waits for the writer, so the
  // first read does not see a spurious end of file. O_NONBLOCK is set after.
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    return common::fail("joystick", "cannot open joystick " + path + ": " + std::strerror(errno));
  }
  common::UniqueFd owned(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    return common::fail("joystick", "cannot stat joystick " + path + ": " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode) || S_ISREG(st.st_mode)) {
    return common::fail("joystick", "joystick " + path +
                                        " is not a device, FIFO or pipe (expected /dev/input/jsN)");
  }
  return JoystickReader(std::move(owned), path);
}

void JoystickReader::apply(JoystickState& state, const js_event& event) noexcept {
  const bool init = (event.type & JS_EVENT_INIT) != 0;
  const auto kind = static_cast<unsigned>(event.type & ~JS_EVENT_INIT);
  state.last_event_time_ms = event.time;
  if (kind == JS_EVENT_AXIS) {
    state.axis[event.number] = event.value;
  } else if (kind == JS_EVENT_BUTTON) {
    state.button[event.number] = event.value != 0;
    state.button_from_init[event.number] = init;
  } else {
    ++state.unknown_events;
    return;
  }
  if (init) {
    ++state.init_events;
  } else {
    ++state.live_events;
  }
}

std::string JoystickReader::loss_reason() const {
  if (!lost_) return {};
  return loss_errno_ == 0 ? std::string("end of file") : std::string(std::strerror(loss_errno_));
}

JoystickStatus JoystickReader::read_impl(void (*on_event)(void*, const JoystickState&), void* ctx) noexcept {
  if (lost_) return JoystickStatus::device_lost;
  const RecordReadEnd end = read_records<js_event>(fd_.get(), partial_, partial_len_, [&](const js_event& e) {
    apply(state_, e);
    if (on_event != nullptr) on_event(ctx, state_);
    return true;
  });
  if (end.kind == RecordReadEnd::Kind::drained) return JoystickStatus::ok;
  lost_ = true;
  loss_errno_ = end.error_number;  // 0 = end of file
  return JoystickStatus::device_lost;
}

}  // namespace rcss
