#include "hal/i2c/bus.hpp"

#include <array>
#include <cstdio>

namespace hal::i2c {

common::Result<void> write_register(Bus& bus, std::uint8_t address, std::uint8_t reg, std::uint8_t value) {
  const std::array<std::uint8_t, 2> msg{reg, value};
  return bus.transfer(address, msg, {});
}

common::Result<void> read_registers(Bus& bus, std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out) {
  const std::array<std::uint8_t, 1> msg{reg};
  return bus.transfer(address, msg, out);
}

std::string describe(const Bus& bus, std::uint8_t address) {
  char hex[8];
  std::snprintf(hex, sizeof hex, "0x%02x", address);
  return std::string(hex) + " on " + bus.name();
}

}  // namespace hal::i2c
