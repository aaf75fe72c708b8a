#pragma once
// When the drive loop sends a wheel command. The daemon zeroes the wheels
// when no fresh drive command arrived for its deadman timeout (0.5 s by
// default), so the client resends the current command at a fixed rate
// (20 Hz) even while the stick is held still: the daemon's deadman then fires
// only when the link is really lost. A changed command goes out at once,
// but no more often than min_interval (a joystick can report axis motion at
// hundreds of Hz); a stop (both wheels zero) never waits.
//
// Pure logic with the time passed in, so tests drive it with any clock.

#include <chrono>
#include <optional>

#include "common/clock.hpp"
#include "rcss/teleop_mapping.hpp"

namespace rcss {

/// Timing of drive commands.
struct ScheduleSettings {
  common::Duration resend_period = std::chrono::milliseconds(50);  ///< [ns] 20 Hz while unchanged
  common::Duration min_interval = std::chrono::milliseconds(10);   ///< [ns] between changed commands
};

/// Decides, for each moment, whether to send and what.
class CommandScheduler {
 public:
  explicit CommandScheduler(const ScheduleSettings& settings = {}) noexcept : settings_(settings) {}

  /// The command to send at `now`, given the command the operator wants;
  /// nullopt when nothing is due. Records the send when it returns a value.
  [[nodiscard]] std::optional<WheelCommand> poll(common::Duration now, const WheelCommand& desired) noexcept;
  /// The time poll() next has something to send if `desired` stays as it
  /// was at the last poll (the drive loop's poll(2) timeout).
  [[nodiscard]] common::Duration next_due() const noexcept;
  /// Forgets the last send: the next poll() sends at once.
  void reset() noexcept { sent_any_ = false; pending_ = false; }
  /// The last command handed out, if any.
  [[nodiscard]] std::optional<WheelCommand> last_sent() const noexcept {
    return sent_any_ ? std::optional<WheelCommand>(last_) : std::nullopt;
  }
  /// The settings in use.
  [[nodiscard]] const ScheduleSettings& settings() const noexcept { return settings_; }

 private:
  ScheduleSettings settings_;
  bool sent_any_ = false;
  bool pending_ = false;  // the last poll saw a change it could not send yet
  WheelCommand last_{};
  common::Duration last_time_{0};
};

}  // namespace rcss
