#pragma once
// Typed messages of the board protocol (hal/serial/PROTOCOL.md) and their
// fixed-point little-endian payloads. pack_* fill a Frame; parse_* check the
// type and exact length and return nullopt for anything malformed.

#include <array>
#include <cstdint>
#include <limits>
#include <optional>

#include "hal/serial/frame.hpp"

namespace hal::serial {

/// The protocol version this code speaks (HELLO / HELLO_REPLY).
inline constexpr std::uint8_t kProtocolVersion = 1;
/// The MCM stops its motors when no setpoint arrives for this long [ms].
inline constexpr std::uint32_t kWatchdogMs = 200;
/// Most sonars an SCM reports.
inline constexpr std::size_t kMaxBoardSonars = 16;
/// Most bytes one I2C pass-through transfer may write or read.
inline constexpr std::size_t kMaxI2cBytes = 32;

/// Message types (byte 3 of a frame).
enum class MsgType : std::uint8_t {
  hello = 0x01,           ///< host -> board
  hello_reply = 0x02,     ///< board -> host
  status = 0x03,          ///< board -> host, fault bits
  set_wheel_velocity = 0x10,  ///< host -> MCM
  set_pid_gains = 0x11,   ///< host -> MCM
  pid_gains_ack = 0x12,   ///< MCM -> host
  encoder_feedback = 0x13,  ///< MCM -> host
  motor_enable = 0x14,    ///< host -> MCM
  sonar_ranges = 0x20,    ///< SCM -> host
  attitude = 0x21,        ///< SCM -> host: compass and caster
  safety = 0x22,          ///< SCM -> host: bumpers and emergency stop
  estop_request = 0x23,   ///< host -> SCM
  estop_reset = 0x24,     ///< host -> SCM
  i2c_transfer = 0x25,    ///< host -> SCM
  i2c_result = 0x26,      ///< SCM -> host
  power_status = 0x27,    ///< SCM -> host: the battery monitor (10 Hz)
};

/// Which board a HELLO_REPLY comes from.
enum class BoardKind : std::uint8_t { mcm = 1, scm = 2 };

/// MCM fault bits (STATUS).
inline constexpr std::uint16_t kMcmWatchdogTripped = 1U << 0U;
inline constexpr std::uint16_t kMcmOvercurrent = 1U << 1U;
inline constexpr std::uint16_t kMcmPowerCut = 1U << 2U;
inline constexpr std::uint16_t kMcmMotorsDisabled = 1U << 3U;
/// SCM fault bits (STATUS).
inline constexpr std::uint16_t kScmSonarFault = 1U << 0U;
inline constexpr std::uint16_t kScmCompassFault = 1U << 1U;
inline constexpr std::uint16_t kScmI2cFault = 1U << 2U;
/// SAFETY estop_flags bits.
inline constexpr std::uint8_t kEstopLatched = 1U << 0U;
inline constexpr std::uint8_t kEstopByBumper = 1U << 1U;
inline constexpr std::uint8_t kEstopByButton = 1U << 2U;
inline constexpr std::uint8_t kEstopByHost = 1U << 3U;
/// SONAR_RANGES value meaning "no echo".
inline constexpr std::uint16_t kNoEcho = 0xFFFF;

struct Hello {
  std::uint8_t protocol_version = kProtocolVersion;
};
struct HelloReply {
  std::uint8_t protocol_version = kProtocolVersion;
  BoardKind kind = BoardKind::mcm;
  std::uint8_t firmware_major = 0;
  std::uint8_t firmware_minor = 0;
};
struct StatusMsg {
  std::uint16_t fault_bits = 0;
  std::uint16_t rx_bad_frames = 0;  ///< the board's own count, wraps
};
struct WheelVelocity {
  double left_rad_s = 0.0;   ///< [rad/s], sent as int16 milli-rad/s
  double right_rad_s = 0.0;  ///< [rad/s]
};
struct PidGains {
  std::uint8_t wheel = 2;  ///< 0 left, 1 right, 2 both
  double kp = 0.0;         ///< [duty/(rad/s)], sent as uint16 x 1e-4
  double ki = 0.0;         ///< [duty/rad]
  double kd = 0.0;         ///< [duty/(rad/s^2)]
};
struct EncoderFeedback {
  std::uint32_t board_time_ms = 0;
  std::array<std::int32_t, 2> ticks{};   ///< [ticks] cumulative, wrapping int32
  std::array<double, 2> speed_rad_s{};   ///< [rad/s]
};
struct MotorEnable {
  bool enable = false;
};
struct SonarRanges {
  std::uint8_t count = 0;
  std::array<std::uint16_t, kMaxBoardSonars> range_mm{};  ///< kNoEcho = no echo
};
struct Attitude {
  double compass_heading_deg = 0.0;  ///< [deg] (-180, 180], CCW positive, int16 centi-deg
  double caster_angle_deg = 0.0;     ///< [deg]
};
struct Safety {
  std::uint8_t bumper_bits = 0;
  std::uint8_t estop_flags = 0;
};
struct I2cTransfer {
  std::uint8_t tag = 0;
  std::uint8_t address = 0;  ///< 7-bit
  std::uint8_t write_len = 0;
  std::uint8_t read_len = 0;
  std::array<std::uint8_t, kMaxI2cBytes> data{};
};
/// POWER_STATUS flags and "not measured" markers.
inline constexpr std::uint8_t kPowerBatteryPresent = 1U << 0U;
inline constexpr std::uint16_t kPowerNoVoltage = 0xFFFF;
inline constexpr std::int16_t kPowerNoCurrent = std::numeric_limits<std::int16_t>::min();
inline constexpr std::uint16_t kPowerNoCharge = 0xFFFF;
inline constexpr std::int16_t kPowerNoTemperature = std::numeric_limits<std::int16_t>::min();
/// The SCM's battery monitor. A value the board does not have is nullopt
/// (sent as its marker above); present false = the board has no monitor.
struct PowerStatus {
  bool present = false;
  std::optional<double> voltage_v;       ///< [V], u16 millivolts
  std::optional<double> current_a;       ///< [A] discharge positive, i16 centiamps
  std::optional<double> charge_fraction; ///< [1] 0..1, u16 in 1e-4 (0..10000)
  std::optional<double> temperature_c;   ///< [degC], i16 centi-degrees
};
/// I2C_RESULT status codes.
enum class I2cStatus : std::uint8_t { ok = 0, nack = 1, bus_error = 2, bad_request = 3 };
struct I2cResult {
  std::uint8_t tag = 0;
  I2cStatus status = I2cStatus::ok;
  std::uint8_t read_len = 0;
  std::array<std::uint8_t, kMaxI2cBytes> data{};
};

/// Builders: the frame gets type, length and payload; seq is the caller's.
Frame pack(const Hello& m) noexcept;
Frame pack(const HelloReply& m) noexcept;
Frame pack(const StatusMsg& m) noexcept;
Frame pack(const WheelVelocity& m) noexcept;
Frame pack(const PidGains& m, MsgType type = MsgType::set_pid_gains) noexcept;
Frame pack(const EncoderFeedback& m) noexcept;
Frame pack(const MotorEnable& m) noexcept;
Frame pack(const SonarRanges& m) noexcept;
Frame pack(const Attitude& m) noexcept;
Frame pack(const Safety& m) noexcept;
Frame pack(const I2cTransfer& m) noexcept;
Frame pack(const I2cResult& m) noexcept;
Frame pack(const PowerStatus& m) noexcept;
/// A frame with no payload (ESTOP_REQUEST, ESTOP_RESET).
Frame pack_empty(MsgType type) noexcept;

std::optional<Hello> parse_hello(const Frame& f) noexcept;
std::optional<HelloReply> parse_hello_reply(const Frame& f) noexcept;
std::optional<StatusMsg> parse_status(const Frame& f) noexcept;
std::optional<WheelVelocity> parse_wheel_velocity(const Frame& f) noexcept;
std::optional<PidGains> parse_pid_gains(const Frame& f) noexcept;
std::optional<EncoderFeedback> parse_encoder_feedback(const Frame& f) noexcept;
std::optional<MotorEnable> parse_motor_enable(const Frame& f) noexcept;
std::optional<SonarRanges> parse_sonar_ranges(const Frame& f) noexcept;
std::optional<Attitude> parse_attitude(const Frame& f) noexcept;
std::optional<Safety> parse_safety(const Frame& f) noexcept;
std::optional<I2cTransfer> parse_i2c_transfer(const Frame& f) noexcept;
std::optional<I2cResult> parse_i2c_result(const Frame& f) noexcept;
std::optional<PowerStatus> parse_power_status(const Frame& f) noexcept;

/// Fixed-point conversions, saturating at the field's range.
[[nodiscard]] std::int16_t to_milli(double v) noexcept;
[[nodiscard]] std::int16_t to_centi(double v) noexcept;
[[nodiscard]] double from_milli(std::int16_t v) noexcept;
[[nodiscard]] double from_centi(std::int16_t v) noexcept;

}  // namespace hal::serial
