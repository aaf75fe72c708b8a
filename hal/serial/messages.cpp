#include "hal/serial/messages.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace hal::serial {

namespace {

std::int16_t saturate16(double scaled) noexcept {
  if (!std::isfinite(scaled)) return 0;  // NaN setpoints become a stop, never garbage
  constexpr double lo = std::numeric_limits<std::int16_t>::min();
  constexpr double hi = std::numeric_limits<std::int16_t>::max();
  return static_cast<std::int16_t>(std::lround(std::fmin(hi, std::fmax(lo, scaled))));
}

std::uint16_t gain_to_u16(double g) noexcept {
  if (!std::isfinite(g) || g <= 0.0) return 0;
  return static_cast<std::uint16_t>(std::lround(std::fmin(65535.0, g * 1e4)));
}

Frame start(MsgType type, std::uint8_t length) noexcept {
  Frame f;
  f.type = static_cast<std::uint8_t>(type);
  f.length = length;
  return f;
}

bool is(const Frame& f, MsgType type, std::size_t length) noexcept {
  return f.type == static_cast<std::uint8_t>(type) && f.length == length;
}

}  // namespace

std::int16_t to_milli(double v) noexcept { return saturate16(v * 1000.0); }
std::int16_t to_centi(double v) noexcept { return saturate16(v * 100.0); }
double from_milli(std::int16_t v) noexcept { return static_cast<double>(v) / 1000.0; }
double from_centi(std::int16_t v) noexcept { return static_cast<double>(v) / 100.0; }

Frame pack(const Hello& m) noexcept {
  Frame f = start(MsgType::hello, 1);
  f.payload[0] = m.protocol_version;
  return f;
}

Frame pack(const HelloReply& m) noexcept {
  Frame f = start(MsgType::hello_reply, 4);
  f.payload[0] = m.protocol_version;
  f.payload[1] = static_cast<std::uint8_t>(m.kind);
  f.payload[2] = m.firmware_major;
  f.payload[3] = m.firmware_minor;
  return f;
}

Frame pack(const StatusMsg& m) noexcept {
  Frame f = start(MsgType::status, 4);
  le::put_u16(&f.payload[0], m.fault_bits);
  le::put_u16(&f.payload[2], m.rx_bad_frames);
  return f;
}

Frame pack(const WheelVelocity& m) noexcept {
  Frame f = start(MsgType::set_wheel_velocity, 4);
  le::put_i16(&f.payload[0], to_milli(m.left_rad_s));
  le::put_i16(&f.payload[2], to_milli(m.right_rad_s));
  return f;
}

Frame pack(const PidGains& m, MsgType type) noexcept {
  Frame f = start(type, 7);
  f.payload[0] = m.wheel;
  le::put_u16(&f.payload[1], gain_to_u16(m.kp));
  le::put_u16(&f.payload[3], gain_to_u16(m.ki));
  le::put_u16(&f.payload[5], gain_to_u16(m.kd));
  return f;
}

Frame pack(const EncoderFeedback& m) noexcept {
  Frame f = start(MsgType::encoder_feedback, 16);
  le::put_u32(&f.payload[0], m.board_time_ms);
  le::put_i32(&f.payload[4], m.ticks[0]);
  le::put_i32(&f.payload[8], m.ticks[1]);
  le::put_i16(&f.payload[12], to_milli(m.speed_rad_s[0]));
  le::put_i16(&f.payload[14], to_milli(m.speed_rad_s[1]));
  return f;
}

Frame pack(const MotorEnable& m) noexcept {
  Frame f = start(MsgType::motor_enable, 1);
  f.payload[0] = m.enable ? 1 : 0;
  return f;
}

Frame pack(const SonarRanges& m) noexcept {
  const std::uint8_t n = m.count > kMaxBoardSonars ? static_cast<std::uint8_t>(kMaxBoardSonars) : m.count;
  Frame f = start(MsgType::sonar_ranges, static_cast<std::uint8_t>(1 + 2 * n));
  f.payload[0] = n;
  for (std::size_t i = 0; i < n; ++i) le::put_u16(&f.payload[1 + 2 * i], m.range_mm[i]);
  return f;
}

Frame pack(const Attitude& m) noexcept {
  Frame f = start(MsgType::attitude, 4);
  // The wire range is (-180, 180]: -180 goes out as +180.
  double heading = std::isfinite(m.compass_heading_deg) ? std::fmod(m.compass_heading_deg, 360.0) : 0.0;
  if (heading > 180.0) heading -= 360.0;
  if (heading <= -180.0) heading += 360.0;
  std::int16_t centi = to_centi(heading);
  if (centi <= -18000) centi = 18000;
  le::put_i16(&f.payload[0], centi);
  le::put_i16(&f.payload[2], to_centi(m.caster_angle_deg));
  return f;
}

Frame pack(const Safety& m) noexcept {
  Frame f = start(MsgType::safety, 2);
  f.payload[0] = m.bumper_bits;
  f.payload[1] = m.estop_flags;
  return f;
}

Frame pack(const I2cTransfer& m) noexcept {
  const std::uint8_t w = m.write_len > kMaxI2cBytes ? static_cast<std::uint8_t>(kMaxI2cBytes) : m.write_len;
  Frame f = start(MsgType::i2c_transfer, static_cast<std::uint8_t>(4 + w));
  f.payload[0] = m.tag;
  f.payload[1] = m.address;
  f.payload[2] = w;
  f.payload[3] = m.read_len;
  std::memcpy(&f.payload[4], m.data.data(), w);
  return f;
}

Frame pack(const I2cResult& m) noexcept {
  const std::uint8_t r = m.read_len > kMaxI2cBytes ? static_cast<std::uint8_t>(kMaxI2cBytes) : m.read_len;
  Frame f = start(MsgType::i2c_result, static_cast<std::uint8_t>(3 + r));
  f.payload[0] = m.tag;
  f.payload[1] = static_cast<std::uint8_t>(m.status);
  f.payload[2] = r;
  std::memcpy(&f.payload[3], m.data.data(), r);
  return f;
}

Frame pack_empty(MsgType type) noexcept { return start(type, 0); }

std::optional<Hello> parse_hello(const Frame& f) noexcept {
  if (!is(f, MsgType::hello, 1)) return std::nullopt;
  return Hello{f.payload[0]};
}

std::optional<HelloReply> parse_hello_reply(const Frame& f) noexcept {
  if (!is(f, MsgType::hello_reply, 4)) return std::nullopt;
  if (f.payload[1] != static_cast<std::uint8_t>(BoardKind::mcm) &&
      f.payload[1] != static_cast<std::uint8_t>(BoardKind::scm)) {
    return std::nullopt;
  }
  return HelloReply{f.payload[0], static_cast<BoardKind>(f.payload[1]), f.payload[2], f.payload[3]};
}

std::optional<StatusMsg> parse_status(const Frame& f) noexcept {
  if (!is(f, MsgType::status, 4)) return std::nullopt;
  return StatusMsg{le::get_u16(&f.payload[0]), le::get_u16(&f.payload[2])};
}

std::optional<WheelVelocity> parse_wheel_velocity(const Frame& f) noexcept {
  if (!is(f, MsgType::set_wheel_velocity, 4)) return std::nullopt;
  return WheelVelocity{from_milli(le::get_i16(&f.payload[0])), from_milli(le::get_i16(&f.payload[2]))};
}

std::optional<PidGains> parse_pid_gains(const Frame& f) noexcept {
  const bool type_ok = f.type == static_cast<std::uint8_t>(MsgType::set_pid_gains) ||
                       f.type == static_cast<std::uint8_t>(MsgType::pid_gains_ack);
  if (!type_ok || f.length != 7 || f.payload[0] > 2) return std::nullopt;
  PidGains g;
  g.wheel = f.payload[0];
  g.kp = le::get_u16(&f.payload[1]) * 1e-4;
  g.ki = le::get_u16(&f.payload[3]) * 1e-4;
  g.kd = le::get_u16(&f.payload[5]) * 1e-4;
  return g;
}

std::optional<EncoderFeedback> parse_encoder_feedback(const Frame& f) noexcept {
  if (!is(f, MsgType::encoder_feedback, 16)) return std::nullopt;
  EncoderFeedback m;
  m.board_time_ms = le::get_u32(&f.payload[0]);
  m.ticks[0] = le::get_i32(&f.payload[4]);
  m.ticks[1] = le::get_i32(&f.payload[8]);
  m.speed_rad_s[0] = from_milli(le::get_i16(&f.payload[12]));
  m.speed_rad_s[1] = from_milli(le::get_i16(&f.payload[14]));
  return m;
}

std::optional<MotorEnable> parse_motor_enable(const Frame& f) noexcept {
  if (!is(f, MsgType::motor_enable, 1) || f.payload[0] > 1) return std::nullopt;
  return MotorEnable{f.payload[0] == 1};
}

std::optional<SonarRanges> parse_sonar_ranges(const Frame& f) noexcept {
  if (f.type != static_cast<std::uint8_t>(MsgType::sonar_ranges) || f.length < 1) return std::nullopt;
  const std::size_t n = f.payload[0];
  if (n > kMaxBoardSonars || f.length != 1 + 2 * n) return std::nullopt;
  SonarRanges m;
  m.count = static_cast<std::uint8_t>(n);
  for (std::size_t i = 0; i < n; ++i) m.range_mm[i] = le::get_u16(&f.payload[1 + 2 * i]);
  return m;
}

std::optional<Attitude> parse_attitude(const Frame& f) noexcept {
  if (!is(f, MsgType::attitude, 4)) return std::nullopt;
  const std::int16_t heading = le::get_i16(&f.payload[0]);
  if (heading <= -18000 || heading > 18000) return std::nullopt;
  return Attitude{from_centi(heading), from_centi(le::get_i16(&f.payload[2]))};
}

Frame pack(const PowerStatus& m) noexcept {
  Frame f = start(MsgType::power_status, 9);
  const auto in = [](const std::optional<double>& v, double scale, double lo, double hi) -> std::optional<double> {
    if (!v || !std::isfinite(*v)) return std::nullopt;
    return std::fmin(hi, std::fmax(lo, std::round(*v * scale)));
  };
  const auto volt = in(m.voltage_v, 1000.0, 0.0, 65534.0);
  const auto amp = in(m.current_a, 100.0, -32767.0, 32767.0);
  const auto charge = in(m.charge_fraction, 10000.0, 0.0, 10000.0);
  const auto temp = in(m.temperature_c, 100.0, -32767.0, 32767.0);
  le::put_u16(&f.payload[0], volt ? static_cast<std::uint16_t>(*volt) : kPowerNoVoltage);
  le::put_i16(&f.payload[2], amp ? static_cast<std::int16_t>(*amp) : kPowerNoCurrent);
  le::put_u16(&f.payload[4], charge ? static_cast<std::uint16_t>(*charge) : kPowerNoCharge);
  le::put_i16(&f.payload[6], temp ? static_cast<std::int16_t>(*temp) : kPowerNoTemperature);
  f.payload[8] = m.present ? kPowerBatteryPresent : 0;
  return f;
}

std::optional<PowerStatus> parse_power_status(const Frame& f) noexcept {
  if (!is(f, MsgType::power_status, 9) || (f.payload[8] & 0xFEU) != 0) return std::nullopt;
  PowerStatus m;
  m.present = (f.payload[8] & kPowerBatteryPresent) != 0;
  const std::uint16_t mv = le::get_u16(&f.payload[0]);
  const std::int16_t ca = le::get_i16(&f.payload[2]);
  const std::uint16_t q = le::get_u16(&f.payload[4]);
  const std::int16_t cc = le::get_i16(&f.payload[6]);
  if (q != kPowerNoCharge && q > 10000) return std::nullopt;  // out of range: a corrupt frame
  if (mv != kPowerNoVoltage) m.voltage_v = mv / 1000.0;
  if (ca != kPowerNoCurrent) m.current_a = ca / 100.0;
  if (q != kPowerNoCharge) m.charge_fraction = q / 10000.0;
  if (cc != kPowerNoTemperature) m.temperature_c = cc / 100.0;
  return m;
}

std::optional<Safety> parse_safety(const Frame& f) noexcept {
  if (!is(f, MsgType::safety, 2) || (f.payload[1] & 0xF0U) != 0) return std::nullopt;
  return Safety{f.payload[0], f.payload[1]};
}

std::optional<I2cTransfer> parse_i2c_transfer(const Frame& f) noexcept {
  if (f.type != static_cast<std::uint8_t>(MsgType::i2c_transfer) || f.length < 4) return std::nullopt;
  I2cTransfer m;
  m.tag = f.payload[0];
  m.address = f.payload[1];
  m.write_len = f.payload[2];
  m.read_len = f.payload[3];
  if (m.address > 0x7F || m.write_len > kMaxI2cBytes || m.read_len > kMaxI2cBytes ||
      f.length != 4 + m.write_len) {
    return std::nullopt;
  }
  std::memcpy(m.data.data(), &f.payload[4], m.write_len);
  return m;
}

std::optional<I2cResult> parse_i2c_result(const Frame& f) noexcept {
  if (f.type != static_cast<std::uint8_t>(MsgType::i2c_result) || f.length < 3) return std::nullopt;
  I2cResult m;
  m.tag = f.payload[0];
  if (f.payload[1] > 3) return std::nullopt;
  m.status = static_cast<I2cStatus>(f.payload[1]);
  m.read_len = f.payload[2];
  if (m.read_len > kMaxI2cBytes || f.length != 3 + m.read_len) return std::nullopt;
  std::memcpy(m.data.data(), &f.payload[3], m.read_len);
  return m;
}

}  // namespace hal::serial
