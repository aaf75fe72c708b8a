#pragma once
// The Linux i2c-dev bus: one combined write/read transaction per transfer()
// through ioctl(I2C_RDWR), so the repeated start of a register read is kept.

#include <linux/i2c-dev.h>
#include <linux/i2c.h>

#include <array>
#include <memory>

#include "common/unique_fd.hpp"
#include "hal/i2c/bus.hpp"

namespace hal::i2c {

/// Fills `msgs` for one transfer (a write message if `send` is non-empty,
/// then a read message if `recv` is); returns how many were filled.
/// Exposed so the argument building is unit-tested without /dev/i2c-*.
std::size_t build_rdwr(std::uint8_t address, std::span<const std::uint8_t> send, std::span<std::uint8_t> recv,
                       std::array<i2c_msg, 2>& msgs) noexcept;

class LinuxI2cBus final : public Bus {
 public:
  /// Opens e.g. "/dev/i2c-1". Errors: "no_device" (path missing: is i2c-dev
  /// loaded?), "not_i2c" (no I2C_RDWR support), "io".
  static common::Result<std::unique_ptr<LinuxI2cBus>> open(const std::string& path);

  common::Result<void> transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                std::span<std::uint8_t> recv) override;
  [[nodiscard]] std::string name() const override { return path_; }

 private:
  LinuxI2cBus(common::UniqueFd fd, std::string path) : fd_(std::move(fd)), path_(std::move(path)) {}
  common::UniqueFd fd_;
  std::string path_;
};

}  // namespace hal::i2c
