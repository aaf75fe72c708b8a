#pragma once
// One board (or one bus of sensors) behind the composite BoardRobot: the MCM
// over serial, a CAN drive pair, the SCM over serial, I2C chips. Each part
// fills only the SensorFrame fields it owns; BoardRobot runs the lifecycle
// and combines their statuses and health. Cyclic calls never throw, never
// allocate and never block for long (parts read from a snapshot their own
// reader thread keeps fresh).

#include <cstdint>
#include <string>

#include "common/result.hpp"
#include "hal/robot.hpp"

namespace hal::boards {

/// Health of one part, merged into SensorFrame::health by BoardRobot.
struct PartHealth {
  bool ok = true;                ///< answering within its timeout
  std::uint32_t bad_frames = 0;  ///< frames dropped since configure
  std::uint32_t timeouts = 0;    ///< silences since configure
};

/// A part's health across reads, kept the same way by every board driver.
/// A change from answering to silent counts one timeout: a board that stays
/// silent for a minute is one silence, not one per control tick.
class HealthWatch {
 public:
  /// Starts over (at configure): healthy, and with one grace period from
  /// `now` in which a board that has sent nothing yet still counts as fresh.
  void restart(common::Duration now) noexcept {
    health_ = PartHealth{};
    was_fresh_ = true;
    restarted_at_ = now;
  }
  /// True while nothing was received since restart() and `grace` has not passed.
  [[nodiscard]] bool in_grace(common::Duration now, common::Duration grace, bool received_any) const noexcept {
    return !received_any && now - restarted_at_ <= grace;
  }
  /// One read's verdict: `fresh` = data within the silence timeout, `ok` =
  /// fresh and free of faults, `bad_frames` = the link's running count.
  void record(bool fresh, bool ok, std::uint32_t bad_frames) noexcept {
    if (was_fresh_ && !fresh) ++health_.timeouts;
    was_fresh_ = fresh;
    health_.ok = ok;
    health_.bad_frames = bad_frames;
  }
  [[nodiscard]] const PartHealth& health() const noexcept { return health_; }
  [[nodiscard]] bool ok() const noexcept { return health_.ok; }

 private:
  PartHealth health_;
  bool was_fresh_ = true;
  common::Duration restarted_at_{0};  // steady time
};

class BoardPart {
 public:
  BoardPart() = default;
  virtual ~BoardPart() = default;
  BoardPart(const BoardPart&) = delete;
  BoardPart& operator=(const BoardPart&) = delete;
  BoardPart(BoardPart&&) = delete;
  BoardPart& operator=(BoardPart&&) = delete;

  /// Name used in errors, e.g. "mcm (/dev/ttyUSB0)".
  [[nodiscard]] virtual std::string name() const = 0;
  /// True when this part drives the wheels (exactly one per robot).
  [[nodiscard]] virtual bool drives_wheels() const noexcept { return false; }
  /// Opens the device and checks the board's protocol version.
  virtual common::Result<void> configure() = 0;
  /// Powers the motors with zero setpoints (motor parts).
  virtual common::Result<void> activate() { return {}; }
  /// Commands zero and removes motor power (motor parts).
  virtual common::Result<void> deactivate() { return {}; }
  /// Closes the device; called on a failed configure and on destruction.
  virtual void shutdown() noexcept {}

  /// Fills the fields this part owns from its latest snapshot. Returns
  /// Status::deactivate when the device is gone (line hung up, unplugged),
  /// Status::error when it is there but silent or faulty.
  [[nodiscard]] virtual Status read(common::Duration now, SensorFrame& out) noexcept = 0;
  /// Sends wheel setpoints (motor parts only).
  [[nodiscard]] virtual Status write(const WheelCommand& /*cmd*/) noexcept { return Status::ok; }
  /// Cuts motor power / latches the board's emergency stop.
  [[nodiscard]] virtual Status emergency_stop() noexcept { return Status::ok; }
  /// Clears the board's latched emergency stop.
  [[nodiscard]] virtual Status reset_emergency_stop() noexcept { return Status::ok; }
  /// Health as of the last read().
  [[nodiscard]] virtual PartHealth health() const noexcept = 0;
};

}  // namespace hal::boards
