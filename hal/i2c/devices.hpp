#pragma once
// Drivers for the expansion sensors a lab adds most often, from their
// datasheets' register maps (Devantech SRF08, CMPS12 / CMPS03 compatible).
//
// SRF08 (default address 0x70, i.e. 0xE0 in 8-bit notation):
//   write reg 0 = command (0x50 inches, 0x51 cm, 0x52 microseconds),
//   write reg 1 = max analogue gain (0..31), write reg 2 = range register
//   (max range = reg * 43 mm + 43 mm). Read reg 0 = software revision, 0xFF
//   while ranging (the chip does not answer then); reg 1 = light sensor;
//   regs 2-3 = first echo, high byte first, in the unit of the command
//   (0 = no echo). Ranging takes up to 65 ms.
// CMPS12 / CMPS03 (default address 0x60, i.e. 0xC0): read reg 0 = software
//   version, reg 1 = bearing 0..255 for a full circle, regs 2-3 = bearing in
//   tenths of a degree 0..3599, high byte first; clockwise from magnetic north.

#include <cstdint>
#include <optional>

#include "hal/i2c/bus.hpp"

namespace hal::i2c {

inline constexpr std::uint8_t kSrf08DefaultAddress = 0x70;
inline constexpr std::uint8_t kCmpsDefaultAddress = 0x60;

/// SRF08 register and command numbers.
namespace srf08 {
inline constexpr std::uint8_t kCommandReg = 0;
inline constexpr std::uint8_t kRevisionReg = 0;
inline constexpr std::uint8_t kGainReg = 1;
inline constexpr std::uint8_t kLightReg = 1;
inline constexpr std::uint8_t kRangeReg = 2;
inline constexpr std::uint8_t kEcho1HighReg = 2;
inline constexpr std::uint8_t kRangeInches = 0x50;
inline constexpr std::uint8_t kRangeCm = 0x51;
inline constexpr std::uint8_t kRangeMicroseconds = 0x52;
inline constexpr std::uint8_t kBusy = 0xFF;  ///< what reg 0 reads while ranging
/// [m] the range register's maximum range: reg * 43 mm + 43 mm.
[[nodiscard]] constexpr double max_range_m(std::uint8_t range_reg) noexcept { return (range_reg * 43.0 + 43.0) / 1000.0; }
/// The smallest range register value covering `range_m` (255 caps at 11 m).
[[nodiscard]] std::uint8_t range_reg_for(double range_m) noexcept;
}  // namespace srf08

/// CMPS12 / CMPS03 register numbers.
namespace cmps {
inline constexpr std::uint8_t kVersionReg = 0;
inline constexpr std::uint8_t kBearing8Reg = 1;
inline constexpr std::uint8_t kBearing16HighReg = 2;
}  // namespace cmps

class Srf08 {
 public:
  Srf08(Bus& bus, std::uint8_t address = kSrf08DefaultAddress) noexcept : bus_(bus), address_(address) {}
  /// Reads reg 0; 0xFF means ranging in progress.
  common::Result<std::uint8_t> software_revision();
  /// Writes the gain (0..31) and the range register for `max_range_m`.
  common::Result<void> set_gain_and_range(std::uint8_t max_gain, double max_range_m);
  /// Starts one ranging in centimetres (command 0x51 to reg 0).
  common::Result<void> start_ranging_cm();
  /// nullopt while ranging (NACK or 0xFF); otherwise the first echo [cm], 0 = no echo.
  common::Result<std::optional<std::uint16_t>> read_range_cm();
  [[nodiscard]] std::uint8_t address() const noexcept { return address_; }

 private:
  Bus& bus_;
  std::uint8_t address_;
};

class Cmps {
 public:
  Cmps(Bus& bus, std::uint8_t address = kCmpsDefaultAddress) noexcept : bus_(bus), address_(address) {}
  /// Reads reg 0 (the chip answers: it is there).
  common::Result<std::uint8_t> software_version();
  /// [deg] bearing in [0, 360), clockwise from north (regs 2-3 / 10).
  common::Result<double> bearing_deg();
  [[nodiscard]] std::uint8_t address() const noexcept { return address_; }

 private:
  Bus& bus_;
  std::uint8_t address_;
};

/// INA226 current / voltage / power monitor (Texas Instruments; default
/// address 0x40 with A0 = A1 = GND). 16-bit registers, high byte first; a
/// write sets the register pointer (and a value), a read starts at it.
///   0x00 configuration (power-on 0x4127: continuous shunt and bus, 1.1 ms
///   each, 1 average), 0x01 shunt voltage (signed, 2.5 uV/LSB), 0x02 bus
///   voltage (1.25 mV/LSB, 0..40.96 V), 0xFE manufacturer ID 0x5449 ("TI"),
///   0xFF die ID 0x2260. The current is the shunt voltage over the shunt
///   resistance (the calibration and current registers are not used).
namespace ina226 {
inline constexpr std::uint8_t kDefaultAddress = 0x40;
inline constexpr std::uint8_t kConfigReg = 0x00;
inline constexpr std::uint8_t kShuntVoltageReg = 0x01;
inline constexpr std::uint8_t kBusVoltageReg = 0x02;
inline constexpr std::uint8_t kManufacturerIdReg = 0xFE;
inline constexpr std::uint8_t kDieIdReg = 0xFF;
inline constexpr std::uint16_t kManufacturerId = 0x5449;
inline constexpr std::uint16_t kDieId = 0x2260;
inline constexpr std::uint16_t kPowerOnConfig = 0x4127;
inline constexpr double kShuntVoltsPerLsb = 2.5e-6;  ///< [V]
inline constexpr double kBusVoltsPerLsb = 1.25e-3;   ///< [V]
}  // namespace ina226

/// One reading of an INA226.
struct PowerReading {
  double bus_voltage_v = 0.0;  ///< [V] at the bus pin (the pack terminals)
  double current_a = 0.0;      ///< [A] shunt voltage / shunt resistance, positive out of the pack
};

class Ina226 {
 public:
  /// `shunt_ohm` > 0: the shunt the current flows through.
  Ina226(Bus& bus, double shunt_ohm, std::uint8_t address = ina226::kDefaultAddress) noexcept
      : bus_(bus), address_(address), shunt_ohm_(shunt_ohm) {}
  /// Checks the manufacturer and die IDs; errors name the chip and bus.
  common::Result<void> identify();
  /// Bus voltage and current.
  common::Result<PowerReading> read();
  [[nodiscard]] std::uint8_t address() const noexcept { return address_; }

 private:
  common::Result<std::uint16_t> read_u16(std::uint8_t reg);
  Bus& bus_;
  std::uint8_t address_;
  double shunt_ohm_;
};

/// Converts a compass bearing (clockwise from north) into the HAL's heading:
/// (-180, 180], counter-clockwise positive, 0 along world +x; world +x lies
/// at compass bearing `x_axis_bearing_deg` (0 when +x points north).
[[nodiscard]] double heading_from_bearing(double bearing_deg, double x_axis_bearing_deg) noexcept;
/// The inverse: the bearing a chip shows for a HAL heading.
[[nodiscard]] double bearing_from_heading(double heading_deg, double x_axis_bearing_deg) noexcept;

}  // namespace hal::i2c
