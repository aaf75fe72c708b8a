#pragma once
// The Linux joystick API reader (Documentation/input/joydev/joystick-api.rst).
// It reads `struct js_event` records from ANY file descriptor: a real
// /dev/input/jsN, a FIFO or a pipe(2) (tests and scripts feed records that
// way; this machine has no input devices). The device reports its initial
// state as events flagged JS_EVENT_INIT right after open; the reader keeps
// them apart from live events, because a button that was already held when
// the device was opened must not count as a deliberate press (deadman).
//
// read_available() is the cyclic call of the drive loop: it never blocks,
// never allocates and never throws.

#include <linux/joystick.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/result.hpp"
#include "common/unique_fd.hpp"

namespace rcss {

/// js_event.number is a byte, so these capacities cover every device.
inline constexpr std::size_t kMaxJoystickAxes = 256;
inline constexpr std::size_t kMaxJoystickButtons = 256;
/// Largest magnitude of a joystick axis value.
inline constexpr double kJoystickAxisMax = 32767.0;

/// Everything the device has reported so far.
struct JoystickState {
  std::array<std::int16_t, kMaxJoystickAxes> axis{};  ///< raw value, -32767..32767 (-32768 possible)
  std::array<bool, kMaxJoystickButtons> button{};     ///< true = pressed
  /// True while the button's current value came from a JS_EVENT_INIT
  /// record, i.e. it was already in that state when the device opened.
  std::array<bool, kMaxJoystickButtons> button_from_init{};
  std::uint32_t last_event_time_ms = 0;  ///< js_event.time of the latest record [ms, device clock]
  std::uint64_t live_events = 0;         ///< records without JS_EVENT_INIT
  std::uint64_t init_events = 0;         ///< records with JS_EVENT_INIT
  std::uint64_t unknown_events = 0;      ///< records of an unknown type (ignored)

  /// Axis `index` scaled to [-1, 1]; 0 for an index never reported.
  [[nodiscard]] double axis_normalised(std::size_t index) const noexcept;
  /// True when button `index` is pressed by a live event (not only by the
  /// initial state reported at open).
  [[nodiscard]] bool button_held_live(std::size_t index) const noexcept;
};

/// Outcome of one read_available() call.
enum class JoystickStatus : std::uint8_t {
  ok,           ///< zero or more records consumed, device still there
  device_lost,  ///< EOF (writer closed, device unplugged) or a read error: stop the robot
};

/// Reads js_event records from a file descriptor it owns.
class JoystickReader {
 public:
  /// Takes `fd` and switches it to non-blocking reads. `name` is used in
  /// error messages (the device path).
  JoystickReader(common::UniqueFd fd, std::string name);
  JoystickReader(const JoystickReader&) = delete;
  JoystickReader& operator=(const JoystickReader&) = delete;
  JoystickReader(JoystickReader&&) noexcept = default;
  JoystickReader& operator=(JoystickReader&&) noexcept = default;
  ~JoystickReader() = default;

  /// Opens `path` for reading. A FIFO open blocks until a writer opens it
  /// (that is what a FIFO does); a device node opens at once.
  [[nodiscard]] static common::Result<JoystickReader> open(const std::string& path);

  /// Consumes every record available now, updating state(). Records split
  /// across reads are reassembled. Never blocks.
  JoystickStatus read_available() noexcept { return read_impl(nullptr, nullptr); }
  /// Same, calling `on_event(state())` after each record is applied, so a
  /// press followed by a push in one read is seen as two steps (the deadman
  /// rule depends on the order). `on_event` must not throw.
  template <class OnEvent>
  JoystickStatus read_available(OnEvent& on_event) noexcept {
    return read_impl([](void* ctx, const JoystickState& s) { (*static_cast<OnEvent*>(ctx))(s); }, &on_event);
  }

  /// The descriptor to poll(2) for POLLIN.
  [[nodiscard]] int fd() const noexcept { return fd_.get(); }
  /// What the device has reported.
  [[nodiscard]] const JoystickState& state() const noexcept { return state_; }
  /// Why the device was lost ("end of file", or the read error's text);
  /// empty while the device is there.
  [[nodiscard]] std::string loss_reason() const;
  /// Device name used in messages.
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// Applies one record to the state (exposed for the experiment runner and tests).
  static void apply(JoystickState& state, const js_event& event) noexcept;

 private:
  JoystickStatus read_impl(void (*on_event)(void*, const JoystickState&), void* ctx) noexcept;
  common::UniqueFd fd_;
  std::string name_;
  JoystickState state_;
  std::array<unsigned char, sizeof(js_event)> partial_{};
  std::size_t partial_len_ = 0;
  bool lost_ = false;
  int loss_errno_ = 0;  // 0 = end of file

};

}  // namespace rcss
