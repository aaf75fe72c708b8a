#pragma once
// A simulated I2C bus: transfers go to simulated chips whose registers
// behave as the datasheets say and whose measurements are fed by the
// simulator (set_range_m, set_bearing_deg). The real drivers run on it
// unchanged (STYLE.md: simulate the bus, not the driver). Time is explicit
// (set_time), so tests need no real waiting. Thread-safe: the board
// emulator's feeder and the SCM pass-through may use it from two threads.

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>

#include "common/clock.hpp"
#include "hal/i2c/bus.hpp"

namespace hal::i2c {

/// One chip on the simulated bus.
class SimChip {
 public:
  virtual ~SimChip() = default;
  /// A write message (register pointer first). False = NACK.
  virtual bool on_write(std::span<const std::uint8_t> bytes, common::Duration now) = 0;
  /// A read message from the register pointer on. False = NACK.
  virtual bool on_read(std::span<std::uint8_t> out, common::Duration now) = 0;
};

/// SRF08 ultrasonic ranger registers (see devices.hpp).
class SimSrf08 final : public SimChip {
 public:
  static constexpr std::uint8_t kSoftwareRevision = 11;
  static constexpr common::Duration kRangingTime = std::chrono::milliseconds(65);

  /// [m] distance to the nearest echo, fed by the simulator; <= 0 = no echo.
  void set_range_m(double range_m) noexcept { range_m_ = range_m; }
  bool on_write(std::span<const std::uint8_t> bytes, common::Duration now) override;
  bool on_read(std::span<std::uint8_t> out, common::Duration now) override;
  /// Register values as written (gain reg 1, range reg 2), for tests.
  [[nodiscard]] std::uint8_t gain_reg() const noexcept { return gain_reg_; }
  [[nodiscard]] std::uint8_t range_reg() const noexcept { return range_reg_; }

 private:
  [[nodiscard]] bool ranging(common::Duration now) const noexcept { return now < ranging_until_; }
  std::array<std::uint8_t, 36> read_regs_{};
  std::uint8_t pointer_ = 0;
  std::uint8_t gain_reg_ = 31;
  std::uint8_t range_reg_ = 255;
  double range_m_ = 0.0;
  common::Duration ranging_until_{0};
};

/// CMPS12 (CMPS03-compatible registers 0..3) compass.
class SimCmps final : public SimChip {
 public:
  static constexpr std::uint8_t kSoftwareVersion = 5;
  /// [deg] bearing clockwise from north, fed by the simulator.
  void set_bearing_deg(double bearing_deg) noexcept { bearing_deg_ = bearing_deg; }
  bool on_write(std::span<const std::uint8_t> bytes, common::Duration now) override;
  bool on_read(std::span<std::uint8_t> out, common::Duration now) override;

 private:
  std::uint8_t pointer_ = 0;
  double bearing_deg_ = 0.0;
};

/// INA226 power monitor (see devices.hpp): fed the pack's voltage and
/// current by the simulator, it shows them through a shunt of shunt_ohm.
class SimIna226 final : public SimChip {
 public:
  explicit SimIna226(double shunt_ohm = 0.002) noexcept : shunt_ohm_(shunt_ohm) {}
  /// [V] and [A] (discharge positive), fed by the simulator.
  void set(double bus_voltage_v, double current_a) noexcept {
    bus_voltage_v_ = bus_voltage_v;
    current_a_ = current_a;
  }
  bool on_write(std::span<const std::uint8_t> bytes, common::Duration now) override;
  bool on_read(std::span<std::uint8_t> out, common::Duration now) override;

 private:
  [[nodiscard]] std::uint16_t reg(std::uint8_t r) const noexcept;
  double shunt_ohm_;
  double bus_voltage_v_ = 0.0;
  double current_a_ = 0.0;
  std::uint8_t pointer_ = 0;
  std::uint16_t config_ = 0x4127;
};

class SimBus final : public Bus {
 public:
  explicit SimBus(std::string name = "sim-i2c") : name_(std::move(name)) {}
  /// Puts `chip` at the 7-bit `address` (the bus shares ownership).
  void attach(std::uint8_t address, std::shared_ptr<SimChip> chip);
  /// The simulated time chips see.
  void set_time(common::Duration now) noexcept;
  /// Runs `fn(chip)` under the bus lock, to feed a chip's measurements.
  template <class Chip, class Fn>
  void feed(const std::shared_ptr<Chip>& chip, Fn&& fn) {
    std::lock_guard lock(mutex_);
    fn(*chip);
  }

  common::Result<void> transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                std::span<std::uint8_t> recv) override;
  [[nodiscard]] std::string name() const override { return name_; }
  /// Transfers served since construction.
  [[nodiscard]] std::size_t transfers() const noexcept;

 private:
  std::string name_;
  mutable std::mutex mutex_;
  std::map<std::uint8_t, std::shared_ptr<SimChip>> chips_;
  common::Duration now_{0};
  std::size_t transfers_ = 0;
};

}  // namespace hal::i2c
