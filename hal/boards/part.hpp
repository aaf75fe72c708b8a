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
