#include "rcss/evdev.hpp"
#include "rcss/record_reader.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <utility>

namespace rcss {

namespace {

bool test_bit(const unsigned char* bits, std::size_t bit) noexcept { return ((bits[bit / 8] >> (bit % 8)) & 1) != 0; }

// Types a working device may send that carry nothing for teleoperation.
bool informational(std::uint16_t type) noexcept {
  switch (type) {
    case EV_MSC:
    case EV_REL:
    case EV_SW:
    case EV_LED:
    case EV_SND:
    case EV_REP:
    case EV_FF:
    case EV_PWR:
    case EV_FF_STATUS:
      return true;
    default:
      return false;
  }
}

}  // namespace

common::Result<void> validate(const EvdevOptions& options) {
  auto check = [](const EvdevAxisRange& r, const std::string& what) -> common::Result<void> {
    if (r.min >= r.max) {
      return common::fail("config", what + ": min " + std::to_string(r.min) + " must be below max " +
                                        std::to_string(r.max));
    }
    if (r.flat < 0) return common::fail("config", what + ": flat " + std::to_string(r.flat) + " must be >= 0");
    return {};
  };
  if (auto r = check(options.default_axis_range, "evdev default axis range"); !r) return r;
  for (const auto& [code, range] : options.axis_ranges) {
    if (code >= ABS_CNT) {
      return common::fail("config", "evdev axis code " + std::to_string(code) + " is out of range (0.." +
                                        std::to_string(ABS_MAX) + ")");
    }
    if (auto r = check(range, "evdev axis " + std::to_string(code) + " range"); !r) return r;
  }
  return {};
}

double EvdevState::axis_normalised(std::size_t code) const noexcept {
  if (code >= axis.size()) return 0.0;
  const EvdevAxisRange& r = range[code];
  const double centre = (static_cast<double>(r.min) + static_cast<double>(r.max)) / 2.0;
  const double half = (static_cast<double>(r.max) - static_cast<double>(r.min)) / 2.0;
  if (half <= 0.0) return 0.0;
  const double offset = static_cast<double>(axis[code]) - centre;
  // An even-sized range (-32768..32767, 0..255) has its centre between two
  // integers: both read as centre, so a resting stick is exactly 0.
  const double flat = std::max(static_cast<double>(r.flat), 0.5);
  if (offset >= -flat && offset <= flat) return 0.0;
  // Devices may report slightly past their advertised range: clamp.
  const double v = offset / half;
  return v < -1.0 ? -1.0 : (v > 1.0 ? 1.0 : v);
}

bool EvdevState::button_held_live(std::size_t code) const noexcept {
  return code < button.size() && button[code] && !button_from_init[code];
}

EvdevReader::EvdevReader(common::UniqueFd fd, std::string name, const EvdevOptions& options, bool query_device)
    : fd_(std::move(fd)), name_(std::move(name)), query_device_(query_device) {
  for (std::size_t code = 0; code < ABS_CNT; ++code) {
    const auto it = options.axis_ranges.find(static_cast<std::uint16_t>(code));
    state_.range[code] = it != options.axis_ranges.end() ? it->second : options.default_axis_range;
    // Start centred: with no report yet an axis means "no motion".
    const EvdevAxisRange& r = state_.range[code];
    state_.axis[code] = static_cast<std::int32_t>((static_cast<std::int64_t>(r.min) + r.max) / 2);
  }
  if (fd_.valid()) {
    const int flags = ::fcntl(fd_.get(), F_GETFL);
    if (flags >= 0) ::fcntl(fd_.get(), F_SETFL, flags | O_NONBLOCK);
    if (query_device_) query_state(state_);
  }
  pending_ = state_;
}

bool EvdevReader::is_evdev(int fd) noexcept {
  int version = 0;
  return ::ioctl(fd, EVIOCGVERSION, &version) == 0;
}

common::Result<EvdevReader> EvdevReader::open(const std::string& path, const EvdevOptions& options) {
  if (auto v = validate(options); !v) return std::move(v).error();
  // Blocking open on purpose (as JoystickReader): a FIFO waits for its writer.
  int fd = -1;
  do {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) return common::fail("joystick", "cannot open evdev device " + path + ": " + std::strerror(errno));
  common::UniqueFd owned(fd);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    return common::fail("joystick", "cannot stat evdev device " + path + ": " + std::strerror(errno));
  }
  if (S_ISDIR(st.st_mode) || S_ISREG(st.st_mode)) {
    return common::fail("joystick", "evdev device " + path +
                                        " is not a device, FIFO or pipe (expected /dev/input/eventN)");
  }
  const bool device = S_ISCHR(st.st_mode);
  if (device && !is_evdev(fd)) {
    return common::fail("joystick", path + " is a character device but not an evdev node (EVIOCGVERSION failed: " +
                                        std::strerror(errno) + "); for /dev/input/jsN use the joystick API");
  }
  return EvdevReader(std::move(owned), path, options, device);
}

void EvdevReader::query_state(EvdevState& into) noexcept {
  std::array<unsigned char, (ABS_CNT + 7) / 8> abs_bits{};
  if (::ioctl(fd_.get(), EVIOCGBIT(EV_ABS, abs_bits.size()), abs_bits.data()) >= 0) {
    for (std::size_t code = 0; code < ABS_CNT; ++code) {
      if (!test_bit(abs_bits.data(), code)) continue;
      input_absinfo info{};
      if (::ioctl(fd_.get(), EVIOCGABS(code), &info) != 0) continue;
      if (info.minimum < info.maximum) into.range[code] = {info.minimum, info.maximum, info.flat};
      into.axis[code] = info.value;
    }
  }
  std::array<unsigned char, (KEY_CNT + 7) / 8> keys{};
  if (::ioctl(fd_.get(), EVIOCGKEY(keys.size()), keys.data()) >= 0) {
    for (std::size_t code = 0; code < KEY_CNT; ++code) {
      into.button[code] = test_bit(keys.data(), code);
      // Held already: not a deliberate press (deadman rule).
      into.button_from_init[code] = into.button[code];
    }
  }
}

std::string EvdevReader::loss_reason() const {
  if (!lost_) return {};
  if (garbage_[0] != '\0') return std::string(garbage_.data());
  return loss_errno_ == 0 ? std::string("end of file") : std::string(std::strerror(loss_errno_));
}

JoystickStatus EvdevReader::lose(int error_number) noexcept {
  lost_ = true;
  loss_errno_ = error_number;
  return JoystickStatus::device_lost;
}

bool EvdevReader::apply(const input_event& e, void (*on_frame)(void*, const EvdevState&), void* ctx) noexcept {
  ++records_;
  auto garbage = [&](const char* what) {
    std::snprintf(garbage_.data(), garbage_.size(),
                  "garbage record %llu (%s: type %u code %u value %d), not a working evdev device",
                  static_cast<unsigned long long>(records_), what, static_cast<unsigned>(e.type),
                  static_cast<unsigned>(e.code), static_cast<int>(e.value));
    return false;
  };
  if (e.type == EV_SYN) {
    if (e.code == SYN_DROPPED) {
      // The kernel's buffer overflowed: records are missing. The state is
      // unknown until the next SYN_REPORT, then re-read (device) or kept
      // with every held button demoted to "not live" (pipe).
      ++pending_.drops;
      pending_.in_sync = false;
      discarding_ = true;
      state_.in_sync = false;
      state_.drops = pending_.drops;
      if (on_frame != nullptr) on_frame(ctx, state_);
      return true;
    }
    if (e.code == SYN_REPORT) {
      if (discarding_) {
        discarding_ = false;
        pending_ = state_;
        if (query_device_) query_state(pending_);
        for (std::size_t code = 0; code < KEY_CNT; ++code) {
          if (pending_.button[code]) pending_.button_from_init[code] = true;
        }
      }
      pending_.in_sync = true;
      ++pending_.frames;
      pending_.last_frame_time_us = static_cast<std::int64_t>(e.input_event_sec) * 1'000'000 +
                                    static_cast<std::int64_t>(e.input_event_usec);
      state_ = pending_;
      if (on_frame != nullptr) on_frame(ctx, state_);
      return true;
    }
    if (e.code == SYN_CONFIG || e.code == SYN_MT_REPORT) return true;
    return garbage("unknown EV_SYN code");
  }
  if (e.type == EV_KEY) {
    if (e.code >= KEY_CNT) return garbage("key code out of range");
    if (e.value < 0 || e.value > 2) return garbage("key value not 0, 1 or 2");
    if (discarding_) return true;
    pending_.button[e.code] = e.value != 0;  // 2 = autorepeat: still held
    if (e.value != 2) pending_.button_from_init[e.code] = false;
    return true;
  }
  if (e.type == EV_ABS) {
    if (e.code >= ABS_CNT) return garbage("axis code out of range");
    if (discarding_) return true;
    pending_.axis[e.code] = e.value;
    return true;
  }
  if (informational(e.type)) {
    ++pending_.ignored_events;
    return true;
  }
  return garbage("unknown event type");
}

JoystickStatus EvdevReader::read_impl(void (*on_frame)(void*, const EvdevState&), void* ctx) noexcept {
  if (lost_) return JoystickStatus::device_lost;
  const RecordReadEnd end = read_records<input_event>(
      fd_.get(), partial_, partial_len_, [&](const input_event& e) { return apply(e, on_frame, ctx); });
  switch (end.kind) {
    case RecordReadEnd::Kind::drained: return JoystickStatus::ok;
    case RecordReadEnd::Kind::error: return lose(end.error_number);
    case RecordReadEnd::Kind::refused: return lose(0);
    case RecordReadEnd::Kind::end_of_file:
      if (partial_len_ != 0) {
        std::snprintf(garbage_.data(), garbage_.size(),
                      "end of file inside a record (%zu of %zu bytes after %llu records)", partial_len_,
                      sizeof(input_event), static_cast<unsigned long long>(records_));
      }
      return lose(0);
  }
  return lose(0);
}

}  // namespace rcss
