#pragma once
// The CAN frame set for motor drives (hal/can/PROTOCOL.md): CANopen-like
// 11-bit identifiers = function code + node id. Pure encode/decode of
// struct can_frame; no sockets here.

#include <linux/can.h>

#include <cstdint>
#include <optional>

namespace hal::can {

inline constexpr std::uint8_t kCanProtocolVersion = 1;
/// A drive in operational state zeroes its setpoint after this long without one [ms].
inline constexpr std::uint32_t kCanWatchdogMs = 200;

/// Function codes (added to the node id, except NMT).
inline constexpr canid_t kNmtId = 0x000;
inline constexpr canid_t kEmcyBase = 0x080;
inline constexpr canid_t kFeedbackBase = 0x180;
inline constexpr canid_t kSetpointBase = 0x200;
inline constexpr canid_t kVersionReplyBase = 0x580;
inline constexpr canid_t kVersionRequestBase = 0x600;
inline constexpr canid_t kHeartbeatBase = 0x700;

/// NMT commands (byte 0 of an NMT frame).
enum class NmtCommand : std::uint8_t { start = 0x01, stop = 0x02, pre_operational = 0x80, reset = 0x81 };
/// Node states (heartbeat byte 0, feedback byte 6).
enum class NodeState : std::uint8_t { boot_up = 0x00, stopped = 0x04, operational = 0x05, pre_operational = 0x7F };

/// Fault bits (feedback byte 7, EMCY byte 2).
inline constexpr std::uint8_t kFaultWatchdog = 1U << 0U;
inline constexpr std::uint8_t kFaultOvercurrent = 1U << 1U;
inline constexpr std::uint8_t kFaultOvertemp = 1U << 2U;
inline constexpr std::uint8_t kFaultEncoder = 1U << 3U;

struct Feedback {
  std::uint8_t node = 0;
  std::int32_t ticks = 0;        ///< [ticks] wrapping
  double speed_rad_s = 0.0;      ///< [rad/s], int16 milli-rad/s on the wire
  NodeState state = NodeState::boot_up;
  std::uint8_t fault_bits = 0;
};
struct VersionReply {
  std::uint8_t node = 0;
  std::uint8_t protocol_version = 0;
  std::uint8_t firmware_major = 0;
  std::uint8_t firmware_minor = 0;
};
struct Heartbeat {
  std::uint8_t node = 0;
  NodeState state = NodeState::boot_up;
};
struct Emergency {
  std::uint8_t node = 0;
  std::uint16_t error_code = 0;
  std::uint8_t fault_bits = 0;
};

can_frame make_nmt(NmtCommand cmd, std::uint8_t node) noexcept;
/// Setpoint [rad/s] as int32 micro-rad/s; NaN sends zero.
can_frame make_setpoint(std::uint8_t node, double wheel_rad_s) noexcept;
can_frame make_version_request(std::uint8_t node) noexcept;
can_frame make_feedback(const Feedback& f) noexcept;
can_frame make_version_reply(const VersionReply& v) noexcept;
can_frame make_heartbeat(const Heartbeat& h) noexcept;
can_frame make_emergency(const Emergency& e) noexcept;

/// Parsers check id, DLC and field ranges; nullopt for anything else.
std::optional<Feedback> parse_feedback(const can_frame& f) noexcept;
std::optional<VersionReply> parse_version_reply(const can_frame& f) noexcept;
std::optional<Heartbeat> parse_heartbeat(const can_frame& f) noexcept;
std::optional<Emergency> parse_emergency(const can_frame& f) noexcept;
/// Drive side: setpoint [rad/s] addressed to `node`.
std::optional<double> parse_setpoint(const can_frame& f, std::uint8_t node) noexcept;
/// Drive side: an NMT command for `node` (or broadcast).
std::optional<NmtCommand> parse_nmt(const can_frame& f, std::uint8_t node) noexcept;
bool is_version_request(const can_frame& f, std::uint8_t node) noexcept;

}  // namespace hal::can
