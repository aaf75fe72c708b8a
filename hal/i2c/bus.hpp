#pragma once
// The narrow I2C bus interface: one combined transfer (write `send`, then a
// repeated start and read `recv`), with small register helpers on top. The
// Linux i2c-dev bus, the SCM pass-through and the simulated bus implement it,
// so the SRF08 and CMPS drivers run unchanged on each.

#include <cstdint>
#include <span>
#include <string>

#include "common/result.hpp"

namespace hal::i2c {

class Bus {
 public:
  Bus() = default;
  virtual ~Bus() = default;
  Bus(const Bus&) = delete;
  Bus& operator=(const Bus&) = delete;
  Bus(Bus&&) = delete;
  Bus& operator=(Bus&&) = delete;

  /// Writes `send` to the 7-bit `address`, then reads recv.size() bytes
  /// (either may be empty). Errors: "nack" (no device answered), "io".
  virtual common::Result<void> transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                        std::span<std::uint8_t> recv) = 0;
  /// Bus name for errors, e.g. "/dev/i2c-1".
  [[nodiscard]] virtual std::string name() const = 0;
};

/// Writes one register: [reg, value].
common::Result<void> write_register(Bus& bus, std::uint8_t address, std::uint8_t reg, std::uint8_t value);
/// Reads out.size() consecutive registers starting at `reg`.
common::Result<void> read_registers(Bus& bus, std::uint8_t address, std::uint8_t reg, std::span<std::uint8_t> out);
/// "0x70 on /dev/i2c-1", for messages.
std::string describe(const Bus& bus, std::uint8_t address);

}  // namespace hal::i2c
