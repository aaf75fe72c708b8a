#include "hal/i2c/devices.hpp"

#include <array>
#include <cmath>
#include <cstdio>

namespace hal::i2c {

namespace srf08 {
std::uint8_t range_reg_for(double range_m) noexcept {
  if (!(range_m > 0.043)) return 0;
  const double reg = std::ceil((range_m * 1000.0 - 43.0) / 43.0);
  return reg >= 255.0 ? 255 : static_cast<std::uint8_t>(reg);
}
}  // namespace srf08

common::Result<std::uint8_t> Srf08::software_revision() {
  std::array<std::uint8_t, 1> rev{};
  if (auto r = read_registers(bus_, address_, srf08::kRevisionReg, rev); !r) return std::move(r).error();
  return rev[0];
}

common::Result<void> Srf08::set_gain_and_range(std::uint8_t max_gain, double max_range_m) {
  if (max_gain > 31) {
    return common::fail("bad_config", "SRF08 " + describe(bus_, address_) + ": gain " + std::to_string(max_gain) +
                                          " out of range 0..31");
  }
  if (auto r = write_register(bus_, address_, srf08::kGainReg, max_gain); !r) return r;
  return write_register(bus_, address_, srf08::kRangeReg, srf08::range_reg_for(max_range_m));
}

common::Result<void> Srf08::start_ranging_cm() {
  return write_register(bus_, address_, srf08::kCommandReg, srf08::kRangeCm);
}

common::Result<std::optional<std::uint16_t>> Srf08::read_range_cm() {
  auto rev = software_revision();
  // While ranging the chip ignores the bus: its address NACKs, or a read
  // without the register write sees the pulled-up 0xFF. Both mean "busy".
  if (!rev && rev.error().code == "nack") return std::optional<std::uint16_t>{};
  if (!rev) return std::move(rev).error();
  if (*rev == srf08::kBusy) return std::optional<std::uint16_t>{};
  std::array<std::uint8_t, 2> echo{};
  if (auto r = read_registers(bus_, address_, srf08::kEcho1HighReg, echo); !r) return std::move(r).error();
  return std::optional<std::uint16_t>(static_cast<std::uint16_t>((echo[0] << 8U) | echo[1]));
}

common::Result<std::uint8_t> Cmps::software_version() {
  std::array<std::uint8_t, 1> v{};
  if (auto r = read_registers(bus_, address_, cmps::kVersionReg, v); !r) return std::move(r).error();
  return v[0];
}

common::Result<double> Cmps::bearing_deg() {
  std::array<std::uint8_t, 2> b{};
  if (auto r = read_registers(bus_, address_, cmps::kBearing16HighReg, b); !r) return std::move(r).error();
  const unsigned tenths = (static_cast<unsigned>(b[0]) << 8U) | b[1];
  if (tenths > 3599) {
    return common::fail("bad_reading", "compass " + describe(bus_, address_) + ": bearing register reads " +
                                           std::to_string(tenths) + " (valid 0..3599)");
  }
  return tenths / 10.0;
}

namespace {
double wrap180(double deg) noexcept {
  double d = std::fmod(deg, 360.0);
  if (d <= -180.0) d += 360.0;
  if (d > 180.0) d -= 360.0;
  return d;
}
}  // namespace

double heading_from_bearing(double bearing_deg, double x_axis_bearing_deg) noexcept {
  // Bearings grow clockwise, headings counter-clockwise.
  return wrap180(x_axis_bearing_deg - bearing_deg);
}

double bearing_from_heading(double heading_deg, double x_axis_bearing_deg) noexcept {
  double b = std::fmod(x_axis_bearing_deg - heading_deg, 360.0);
  if (b < 0.0) b += 360.0;
  if (b >= 360.0) b -= 360.0;
  return b;
}

common::Result<std::uint16_t> Ina226::read_u16(std::uint8_t reg) {
  std::array<std::uint8_t, 2> b{};
  if (auto r = read_registers(bus_, address_, reg, b); !r) return std::move(r).error();
  return static_cast<std::uint16_t>((static_cast<unsigned>(b[0]) << 8U) | b[1]);
}

common::Result<void> Ina226::identify() {
  COMMON_TRY_VAR(maker, read_u16(ina226::kManufacturerIdReg));
  COMMON_TRY_VAR(die, read_u16(ina226::kDieIdReg));
  if (*maker != ina226::kManufacturerId || *die != ina226::kDieId) {
    char text[96];
    std::snprintf(text, sizeof text, "manufacturer/die ID 0x%04X/0x%04X, an INA226 reads 0x5449/0x2260", *maker, *die);
    return common::fail("wrong_device", "INA226 at " + describe(bus_, address_) + ": " + text);
  }
  return {};
}

common::Result<PowerReading> Ina226::read() {
  COMMON_TRY_VAR(shunt, read_u16(ina226::kShuntVoltageReg));
  COMMON_TRY_VAR(busv, read_u16(ina226::kBusVoltageReg));
  if ((*busv & 0x8000U) != 0) {
    return common::fail("bad_reading", "INA226 " + describe(bus_, address_) + ": bus voltage register reads 0x" +
                                           std::to_string(*busv) + " (bit 15 is always 0)");
  }
  PowerReading p;
  p.bus_voltage_v = *busv * ina226::kBusVoltsPerLsb;
  p.current_a = static_cast<std::int16_t>(*shunt) * ina226::kShuntVoltsPerLsb / shunt_ohm_;
  return p;
}

}  // namespace hal::i2c
