#pragma once
// The Linux evdev input reader (/dev/input/eventN, Documentation/input/
// input.rst and event-codes.rst): `struct input_event` records from ANY file
// descriptor, like JoystickReader does for js_event. A real device, a FIFO or
// a pipe(2) (tests feed records that way; this machine has no input devices).
//
// evdev differs from the js API in three ways that matter for the deadman:
//  - Records come in frames: EV_KEY / EV_ABS changes, then EV_SYN/SYN_REPORT.
//    A frame is applied as a whole at its SYN_REPORT, so a press and a push
//    sent together are seen together (and the press does not arm the gate).
//  - The kernel may drop records (SYN_DROPPED). Until the next SYN_REPORT the
//    state is unknown: state().in_sync is false and the stick reads as no
//    deadman. After it, a device is re-read through its ioctls and every
//    button held then counts as held at open (not a deliberate press); on a
//    pipe the last known values are kept with the same rule. Either way the
//    operator must release, centre and press again.
//  - Axes are absolute with a range per device and axis. A device gives it
//    through EVIOCGABS; a pipe or FIFO has no ioctl, so the range comes from
//    EvdevOptions (explicit per axis, else the default). This is the seam
//    that lets tests and scripts use the same code path as a device.
//
// A record that cannot come from a working device (unknown type, a code out
// of range, a key value other than 0/1/2, a stream ending inside a record)
// is garbage: the reader reports the device lost with a message naming the
// record, and the drive loop stops the robot. EV_MSC (scan codes) and the
// other informational types (EV_LED, EV_SND, EV_REP, EV_FF, EV_PWR,
// EV_FF_STATUS, EV_REL, EV_SW) are ignored.
//
// read_available() is the cyclic call of the drive loop: it never blocks,
// never allocates and never throws.

#include <linux/input.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "common/result.hpp"
#include "common/unique_fd.hpp"
#include "rcss/joystick.hpp"  // JoystickStatus

namespace rcss {

/// Range of one absolute axis, as EVIOCGABS reports it (struct input_absinfo).
struct EvdevAxisRange {
  std::int32_t min = -32768;  ///< raw value at full travel one way
  std::int32_t max = 32767;   ///< raw value at full travel the other way
  std::int32_t flat = 0;      ///< raw distance from the centre read as centre (hardware deadzone)
};

/// Where axis ranges come from when the descriptor has no EVIOCGABS (a pipe,
/// a FIFO). On a real device the ioctl wins for every axis it reports.
struct EvdevOptions {
  EvdevAxisRange default_axis_range;                  ///< any axis not listed below
  std::map<std::uint16_t, EvdevAxisRange> axis_ranges;  ///< by ABS_* code
};

/// Checks that every range has min < max and 0 <= flat; the error names the axis.
[[nodiscard]] common::Result<void> validate(const EvdevOptions& options);

/// Everything the device has reported, as of the latest complete frame.
struct EvdevState {
  std::array<std::int32_t, ABS_CNT> axis{};      ///< raw EV_ABS values by ABS_* code
  std::array<EvdevAxisRange, ABS_CNT> range{};   ///< range in use per axis
  std::array<bool, KEY_CNT> button{};            ///< EV_KEY by KEY_*/BTN_* code: true = pressed (or autorepeat)
  /// True while the button's value was not seen changing live: it was held
  /// at open or at a resync after SYN_DROPPED (not a deliberate press).
  std::array<bool, KEY_CNT> button_from_init{};
  bool in_sync = true;               ///< false between SYN_DROPPED and the next SYN_REPORT
  std::uint64_t frames = 0;          ///< SYN_REPORTs applied
  std::uint64_t drops = 0;           ///< SYN_DROPPED records seen
  std::uint64_t ignored_events = 0;  ///< EV_MSC and other informational records
  std::int64_t last_frame_time_us = 0;  ///< input_event time of the latest SYN_REPORT [us, device clock]

  /// Axis `code` scaled to [-1, 1] over its range (centre 0, within `flat`,
  /// and at least half a count, of the centre 0, clamped); 0 for a code out
  /// of range.
  [[nodiscard]] double axis_normalised(std::size_t code) const noexcept;
  /// True when `code` is pressed by a live event (see button_from_init).
  [[nodiscard]] bool button_held_live(std::size_t code) const noexcept;
};

/// Reads input_event records from a file descriptor it owns.
class EvdevReader {
 public:
  /// Takes `fd` (switched to non-blocking reads). Ranges from `options`;
  /// when `query_device` is true, each axis's range and the initial axis and
  /// key state are read with EVIOCGABS / EVIOCGKEY (a pipe ignores it).
  /// `name` is used in messages.
  EvdevReader(common::UniqueFd fd, std::string name, const EvdevOptions& options = {}, bool query_device = false);
  EvdevReader(const EvdevReader&) = delete;
  EvdevReader& operator=(const EvdevReader&) = delete;
  EvdevReader(EvdevReader&&) noexcept = default;
  EvdevReader& operator=(EvdevReader&&) noexcept = default;
  ~EvdevReader() = default;

  /// Opens `path` for reading: a character device must answer EVIOCGVERSION
  /// (else it is not an evdev node); a FIFO waits for its writer. Regular
  /// files and directories are refused.
  [[nodiscard]] static common::Result<EvdevReader> open(const std::string& path, const EvdevOptions& options = {});
  /// True when `fd` answers EVIOCGVERSION (an evdev node, not a js one).
  [[nodiscard]] static bool is_evdev(int fd) noexcept;

  /// Consumes every record available now; frames are applied at SYN_REPORT.
  JoystickStatus read_available() noexcept { return read_impl(nullptr, nullptr); }
  /// Same, calling `on_frame(state())` after each applied frame (and once
  /// when a SYN_DROPPED makes the state unknown). `on_frame` must not throw.
  template <class OnFrame>
  JoystickStatus read_available(OnFrame& on_frame) noexcept {
    return read_impl([](void* ctx, const EvdevState& s) { (*static_cast<OnFrame*>(ctx))(s); }, &on_frame);
  }

  /// The descriptor to poll(2) for POLLIN.
  [[nodiscard]] int fd() const noexcept { return fd_.get(); }
  /// The state of the latest complete frame.
  [[nodiscard]] const EvdevState& state() const noexcept { return state_; }
  /// Why the device was lost ("end of file", the read error, or what was
  /// wrong with a record); empty while the device is there.
  [[nodiscard]] std::string loss_reason() const;
  /// Device name used in messages.
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  JoystickStatus read_impl(void (*on_frame)(void*, const EvdevState&), void* ctx) noexcept;
  /// Applies one record; false (with garbage_ set) when it is not valid.
  bool apply(const input_event& event, void (*on_frame)(void*, const EvdevState&), void* ctx) noexcept;
  /// Reads axis and key state from the device (no-op on a pipe); held keys
  /// are marked as not live.
  void query_state(EvdevState& into) noexcept;
  JoystickStatus lose(int error_number) noexcept;

  common::UniqueFd fd_;
  std::string name_;
  bool query_device_ = false;
  EvdevState state_;    // as of the latest SYN_REPORT
  EvdevState pending_;  // the frame being received
  bool discarding_ = false;  // after SYN_DROPPED, until SYN_REPORT
  std::array<unsigned char, sizeof(input_event)> partial_{};
  std::size_t partial_len_ = 0;
  std::uint64_t records_ = 0;  // records read, for messages
  bool lost_ = false;
  int loss_errno_ = 0;  // 0 = end of file or garbage
  std::array<char, 160> garbage_{};  // what was wrong, when a record was garbage
};

}  // namespace rcss
