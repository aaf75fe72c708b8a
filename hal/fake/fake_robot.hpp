#pragma once
// A test double at the HAL interface: sensor readings are set by the test,
// every write is recorded, and faults can be injected. Used by unit tests of
// the layers above; the simulated robot (hal/sim) is for everything else.

#include <vector>

#include "hal/robot.hpp"

namespace hal {

class FakeRobot final : public Robot {
 public:
  explicit FakeRobot(RobotDescription description = {});

  [[nodiscard]] const RobotDescription& description() const noexcept override { return description_; }
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status write(const WheelCommand& cmd) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;

  /// The frame the next read() returns (its t is set to the read time).
  SensorFrame next_frame;
  /// Status the next cyclic calls return (inject a board fault with error;
  /// deactivate also deactivates the robot, as a real unplug does).
  Status inject_status = Status::ok;
  /// Makes configure() fail with this error when set.
  std::optional<common::Error> configure_error;

  /// Every command write() accepted, in order.
  [[nodiscard]] const std::vector<WheelCommand>& writes() const noexcept { return writes_; }
  /// The last accepted command (zero before any).
  [[nodiscard]] WheelCommand last_command() const noexcept;
  /// True while a software emergency stop is latched.
  [[nodiscard]] bool estop_latched() const noexcept { return estop_; }

 protected:
  common::Result<void> on_configure() override;
  common::Result<void> on_activate() override;
  common::Result<void> on_deactivate() override;

 private:
  RobotDescription description_;
  std::vector<WheelCommand> writes_;
  bool estop_ = false;
};

}  // namespace hal
