#include "hal/i2c/sim_bus.hpp"

#include <algorithm>
#include <cmath>

#include "hal/i2c/devices.hpp"

namespace hal::i2c {

bool SimSrf08::on_write(std::span<const std::uint8_t> bytes, common::Duration now) {
  if (ranging(now)) return false;  // the SRF08 ignores the bus while ranging
  if (bytes.empty()) return true;
  pointer_ = bytes[0];
  for (std::size_t i = 1; i < bytes.size(); ++i) {
    const std::uint8_t reg = static_cast<std::uint8_t>(pointer_ + i - 1);
    const std::uint8_t v = bytes[i];
    if (reg == srf08::kCommandReg) {
      if (v != srf08::kRangeInches && v != srf08::kRangeCm && v != srf08::kRangeMicroseconds) continue;
      // The echo is taken at the ping; results appear when ranging ends.
      const bool echo = range_m_ > 0.0 && range_m_ <= srf08::max_range_m(range_reg_);
      double value = 0.0;
      if (echo) {
        if (v == srf08::kRangeCm) value = range_m_ * 100.0;
        if (v == srf08::kRangeInches) value = range_m_ / 0.0254;
        if (v == srf08::kRangeMicroseconds) value = 2.0 * range_m_ / 343.0 * 1e6;  // round trip
      }
      const auto word = static_cast<std::uint16_t>(std::clamp(std::lround(value), 0L, 65535L));
      std::fill(read_regs_.begin() + 2, read_regs_.end(), 0);
      read_regs_[2] = static_cast<std::uint8_t>(word >> 8U);
      read_regs_[3] = static_cast<std::uint8_t>(word & 0xFFU);
      read_regs_[1] = 0x80;  // light sensor: moderate light
      ranging_until_ = now + kRangingTime;
    } else if (reg == srf08::kGainReg) {
      gain_reg_ = static_cast<std::uint8_t>(std::min<int>(v, 31));
    } else if (reg == srf08::kRangeReg) {
      range_reg_ = v;
    }
  }
  return true;
}

bool SimSrf08::on_read(std::span<std::uint8_t> out, common::Duration now) {
  if (ranging(now)) {
    std::fill(out.begin(), out.end(), srf08::kBusy);  // no answer: the bus reads high
    return true;
  }
  read_regs_[0] = kSoftwareRevision;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t reg = pointer_ + i;
    out[i] = reg < read_regs_.size() ? read_regs_[reg] : 0;
  }
  return true;
}

bool SimCmps::on_write(std::span<const std::uint8_t> bytes, common::Duration /*now*/) {
  if (!bytes.empty()) pointer_ = bytes[0];
  return true;
}

bool SimCmps::on_read(std::span<std::uint8_t> out, common::Duration /*now*/) {
  double b = std::fmod(bearing_deg_, 360.0);
  if (b < 0.0) b += 360.0;
  auto tenths = static_cast<unsigned>(std::lround(b * 10.0));
  if (tenths >= 3600) tenths -= 3600;
  std::array<std::uint8_t, 6> regs{kSoftwareVersion, static_cast<std::uint8_t>(tenths * 256 / 3600),
                                   static_cast<std::uint8_t>(tenths >> 8U), static_cast<std::uint8_t>(tenths & 0xFFU),
                                   0, 0};
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t reg = pointer_ + i;
    out[i] = reg < regs.size() ? regs[reg] : 0;
  }
  return true;
}

bool SimIna226::on_write(std::span<const std::uint8_t> bytes, common::Duration /*now*/) {
  if (bytes.empty()) return true;
  pointer_ = bytes[0];
  if (bytes.size() >= 3 && pointer_ == 0x00) config_ = static_cast<std::uint16_t>((bytes[1] << 8U) | bytes[2]);
  return true;
}

std::uint16_t SimIna226::reg(std::uint8_t r) const noexcept {
  switch (r) {
    case 0x00: return config_;
    case 0x01: {
      const double lsb = std::round(current_a_ * shunt_ohm_ / 2.5e-6);
      return static_cast<std::uint16_t>(static_cast<std::int16_t>(std::fmin(32767.0, std::fmax(-32768.0, lsb))));
    }
    case 0x02: return static_cast<std::uint16_t>(std::fmin(32767.0, std::fmax(0.0, std::round(bus_voltage_v_ / 1.25e-3))));
    case 0xFE: return 0x5449;
    case 0xFF: return 0x2260;
    default: return 0;
  }
}

bool SimIna226::on_read(std::span<std::uint8_t> out, common::Duration /*now*/) {
  // Reads return the pointed register, high byte first, and repeat it.
  const std::uint16_t v = reg(pointer_);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<std::uint8_t>(i % 2 == 0 ? v >> 8U : v & 0xFFU);
  return true;
}

void SimBus::attach(std::uint8_t address, std::shared_ptr<SimChip> chip) {
  std::lock_guard lock(mutex_);
  chips_[address] = std::move(chip);
}

void SimBus::set_time(common::Duration now) noexcept {
  std::lock_guard lock(mutex_);
  now_ = now;
}

std::size_t SimBus::transfers() const noexcept {
  std::lock_guard lock(mutex_);
  return transfers_;
}

common::Result<void> SimBus::transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                      std::span<std::uint8_t> recv) {
  std::lock_guard lock(mutex_);
  ++transfers_;
  auto it = chips_.find(address);
  if (it == chips_.end()) return common::fail("nack", describe(*this, address) + ": no device answered");
  if (!send.empty() && !it->second->on_write(send, now_)) {
    return common::fail("nack", describe(*this, address) + ": device did not acknowledge");
  }
  if (!recv.empty() && !it->second->on_read(recv, now_)) {
    return common::fail("nack", describe(*this, address) + ": device did not acknowledge the read");
  }
  return {};
}

}  // namespace hal::i2c
