#include "hal/i2c/linux_bus.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hal::i2c {

std::size_t build_rdwr(std::uint8_t address, std::span<const std::uint8_t> send, std::span<std::uint8_t> recv,
                       std::array<i2c_msg, 2>& msgs) noexcept {
  std::size_t n = 0;
  if (!send.empty()) {
    // i2c_msg::buf is non-const for both directions; the kernel only reads a write buffer.
    msgs[n++] = i2c_msg{address, 0, static_cast<__u16>(send.size()), const_cast<__u8*>(send.data())};
  }
  if (!recv.empty()) {
    msgs[n++] = i2c_msg{address, I2C_M_RD, static_cast<__u16>(recv.size()), recv.data()};
  }
  return n;
}

common::Result<std::unique_ptr<LinuxI2cBus>> LinuxI2cBus::open(const std::string& path) {
  common::UniqueFd fd(::open(path.c_str(), O_RDWR | O_CLOEXEC));
  if (!fd.valid()) {
    const int e = errno;
    if (e == ENOENT) {
      return common::fail("no_device", "I2C bus " + path + " does not exist (modprobe i2c-dev; is the bus enabled?)");
    }
    return common::fail("io", "cannot open I2C bus " + path + ": " + std::strerror(e));
  }
  unsigned long funcs = 0;
  if (::ioctl(fd.get(), I2C_FUNCS, &funcs) != 0 || (funcs & I2C_FUNC_I2C) == 0) {
    return common::fail("not_i2c", path + " is not an I2C adapter with combined transfers (I2C_FUNC_I2C)");
  }
  return std::unique_ptr<LinuxI2cBus>(new LinuxI2cBus(std::move(fd), path));
}

common::Result<void> LinuxI2cBus::transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                           std::span<std::uint8_t> recv) {
  if (address > 0x7F) return common::fail("bad_request", describe(*this, address) + ": not a 7-bit address");
  std::array<i2c_msg, 2> msgs{};
  const std::size_t n = build_rdwr(address, send, recv, msgs);
  if (n == 0) return {};
  i2c_rdwr_ioctl_data data{msgs.data(), static_cast<__u32>(n)};
  if (::ioctl(fd_.get(), I2C_RDWR, &data) < 0) {
    const int e = errno;
    if (e == ENXIO || e == EREMOTEIO) return common::fail("nack", describe(*this, address) + ": no device answered");
    return common::fail("io", describe(*this, address) + ": I2C_RDWR failed: " + std::strerror(e));
  }
  return {};
}

}  // namespace hal::i2c
