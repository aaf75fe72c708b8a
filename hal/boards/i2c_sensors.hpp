#pragma once
// I2C expansion sensors as a BoardPart: SRF08 rangers and a CMPS compass on
// one bus (Linux i2c-dev or the SCM pass-through). A polling thread runs the
// I2cPoller (start all rangings, wait 70 ms, read) and publishes a snapshot;
// read() only copies it. The poller itself takes explicit times, so tests
// run it on the simulated bus without real waiting.

#include <atomic>
#include <optional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "hal/boards/part.hpp"
#include "hal/i2c/bus.hpp"
#include "hal/i2c/devices.hpp"

namespace hal::boards {

/// Where a device's reading goes in the SensorFrame.
struct I2cTarget {
  enum class Kind : std::uint8_t { sonar, extra, compass } kind = Kind::extra;
  std::size_t index = 0;  ///< sonar or extra index
};

struct I2cDeviceConfig {
  enum class Type : std::uint8_t { srf08, cmps, ina226 } type = Type::srf08;
  std::uint8_t address = i2c::kSrf08DefaultAddress;  ///< 7-bit
  I2cTarget target;
  double max_range_m = 3.0;         ///< SRF08: range register and no-echo value [m]
  double min_range_m = 0.03;        ///< SRF08: closer readings clamp here [m]
  std::uint8_t gain = 31;           ///< SRF08: max analogue gain 0..31
  double x_axis_bearing_deg = 0.0;  ///< CMPS: compass bearing of world +x [deg]
  double shunt_ohm = 0.002;         ///< INA226: shunt resistance [ohm]
  double capacity_ah = 2.5;         ///< INA226: the pack's rated capacity [A h] (charge counting)
  std::uint32_t cells_in_series = 8;  ///< INA226: LiFePO4 cells (the first reading's charge, from the resting curve)
};

/// The polling state machine over one bus (no threads).
class I2cPoller {
 public:
  I2cPoller(i2c::Bus& bus, std::vector<I2cDeviceConfig> devices);
  /// Checks every device answers (software revision / version) and writes
  /// SRF08 gain and range. Errors name the device and the bus.
  common::Result<void> probe();
  /// Does whatever is due at `now`; true when a new set of values is ready.
  bool step(common::Duration now);
  /// The latest values, in device order (NaN = failed reading).
  [[nodiscard]] const std::vector<double>& values() const noexcept { return values_; }
  /// The battery from an INA226 (none without one): voltage and current as
  /// read, the charge counted from the first reading (estimated from the
  /// LiFePO4 resting curve then); NaN after a failed reading.
  [[nodiscard]] const std::optional<BatteryState>& battery() const noexcept { return battery_; }
  /// Transfers that failed since construction.
  [[nodiscard]] std::uint32_t errors() const noexcept { return errors_; }
  [[nodiscard]] const std::vector<I2cDeviceConfig>& devices() const noexcept { return devices_; }
  /// Ranging cycle period [ns].
  static constexpr common::Duration kPeriod = std::chrono::milliseconds(100);
  static constexpr common::Duration kRangingWait = std::chrono::milliseconds(70);

 private:
  void read_power(const I2cDeviceConfig& d, common::Duration now);
  i2c::Bus& bus_;
  std::vector<I2cDeviceConfig> devices_;
  std::vector<double> values_;
  bool ranging_ = false;
  common::Duration cycle_start_{0};
  common::Duration next_start_{0};
  std::uint32_t errors_ = 0;
  std::optional<BatteryState> battery_;
  double charge_as_ = 0.0;  // [A s] counted charge
  common::Duration last_power_t_{0};
  bool have_power_ = false;
};

class I2cSensors final : public BoardPart {
 public:
  /// `bus` is owned when `owned_bus` is set, else borrowed (SCM pass-through).
  I2cSensors(std::string name, std::unique_ptr<i2c::Bus> owned_bus, i2c::Bus* borrowed_bus,
             std::vector<I2cDeviceConfig> devices,
             common::Duration silence_timeout = std::chrono::milliseconds(500));
  ~I2cSensors() override { shutdown(); }

  [[nodiscard]] std::string name() const override { return name_; }
  common::Result<void> configure() override;
  void shutdown() noexcept override;
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] PartHealth health() const noexcept override { return health_.health(); }

 private:
  void run() noexcept;

  std::string name_;
  std::unique_ptr<i2c::Bus> owned_bus_;
  i2c::Bus* bus_;
  I2cPoller poller_;
  common::Duration silence_timeout_;
  std::mutex mutex_;  // guards snapshot_ and snapshot_t_
  std::vector<double> snapshot_;
  std::optional<BatteryState> battery_snapshot_;
  common::Duration snapshot_t_{0};
  bool have_all_ = false;  // a complete cycle arrived since configure()
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> errors_{0};
  HealthWatch health_;
};

}  // namespace hal::boards
