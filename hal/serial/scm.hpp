#pragma once
// The Sensors Control Module over serial: sonar ranges, compass, caster
// angle, bumpers, emergency stop, and its I2C pass-through as an i2c::Bus.

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

#include "hal/boards/part.hpp"
#include "hal/i2c/bus.hpp"
#include "hal/serial/board_link.hpp"

namespace hal::serial {

/// What the host knows of the SCM, updated from its frames.
class ScmState {
 public:
  /// Applies one frame received at steady time t.
  void on_frame(const Frame& f, common::Duration t) noexcept;
  /// True when sensor data arrived within `timeout` of `now`.
  [[nodiscard]] bool fresh(common::Duration now, common::Duration timeout) const noexcept;

  SonarRanges sonars;
  Attitude attitude;
  Safety safety;
  std::uint16_t fault_bits = 0;
  PowerStatus power;                ///< the last POWER_STATUS
  common::Duration last_power{0};   ///< steady time of the last POWER_STATUS
  bool have_power = false;          ///< a POWER_STATUS arrived since configure (the board has a monitor)
  common::Duration last_data{0};  ///< steady time of the last SONAR_RANGES
  bool have_data = false;
};

struct ScmConfig {
  std::string device;  ///< e.g. /dev/ttyUSB1
  int baud = 115200;
  /// No sensor data for this long = board silent (fault) [ns].
  common::Duration silence_timeout = std::chrono::milliseconds(300);
  std::chrono::milliseconds hello_timeout{500};
  /// I2C pass-through transfers wait this long for I2C_RESULT.
  std::chrono::milliseconds i2c_timeout{50};
};

class SerialScm final : public boards::BoardPart {
 public:
  /// `description` gives the sonar count and the range used for "no echo".
  SerialScm(ScmConfig config, const RobotDescription& description, BoardLink::Opener opener = {});
  ~SerialScm() override;

  [[nodiscard]] std::string name() const override { return "scm (" + config_.device + ")"; }
  common::Result<void> configure() override;
  void shutdown() noexcept override { link_->stop(); }
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;
  [[nodiscard]] boards::PartHealth health() const noexcept override { return health_.health(); }

  /// The SCM's expansion I2C bus (valid for the SerialScm's lifetime).
  [[nodiscard]] i2c::Bus& i2c_bus() noexcept;
  [[nodiscard]] LinkStats link_stats() const noexcept { return link_->stats(); }

 private:
  class PassThroughBus;

  ScmConfig config_;
  RobotDescription description_;
  mutable std::mutex mutex_;
  ScmState state_;
  std::unique_ptr<BoardLink> link_;
  std::unique_ptr<PassThroughBus> bus_;
  boards::HealthWatch health_;
};

}  // namespace hal::serial
