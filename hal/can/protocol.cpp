#include "hal/can/protocol.hpp"

#include <cmath>
#include <limits>

namespace hal::can {

namespace {

can_frame frame(canid_t id, std::uint8_t dlc) noexcept {
  can_frame f{};
  f.can_id = id;
  f.can_dlc = dlc;
  return f;
}
void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8U);
}
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (unsigned i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8U * i)) & 0xFFU);
}
std::uint16_t get_u16(const std::uint8_t* p) noexcept { return static_cast<std::uint16_t>(p[0] | (p[1] << 8U)); }
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8U) |
         (static_cast<std::uint32_t>(p[2]) << 16U) | (static_cast<std::uint32_t>(p[3]) << 24U);
}
bool is_state(std::uint8_t s) noexcept { return s == 0x00 || s == 0x04 || s == 0x05 || s == 0x7F; }
/// Standard-frame id with the node in the low 7 bits; rejects RTR/ERR/EFF.
bool node_id(const can_frame& f, canid_t base, std::uint8_t& node) noexcept {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) return false;
  const canid_t id = f.can_id & CAN_SFF_MASK;
  if (id <= base || id > base + 0x7F) return false;
  node = static_cast<std::uint8_t>(id - base);
  return true;
}

}  // namespace

can_frame make_nmt(NmtCommand cmd, std::uint8_t node) noexcept {
  can_frame f = frame(kNmtId, 2);
  f.data[0] = static_cast<std::uint8_t>(cmd);
  f.data[1] = node;
  return f;
}

can_frame make_setpoint(std::uint8_t node, double wheel_rad_s) noexcept {
  can_frame f = frame(kSetpointBase + node, 4);
  double micro = std::isfinite(wheel_rad_s) ? wheel_rad_s * 1e6 : 0.0;
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  micro = std::fmin(hi, std::fmax(lo, micro));
  put_u32(f.data, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(micro))));
  return f;
}

can_frame make_version_request(std::uint8_t node) noexcept {
  can_frame f = frame(kVersionRequestBase + node, 1);
  f.data[0] = 0x01;
  return f;
}

can_frame make_feedback(const Feedback& fb) noexcept {
  can_frame f = frame(kFeedbackBase + fb.node, 8);
  put_u32(f.data, static_cast<std::uint32_t>(fb.ticks));
  double milli = std::isfinite(fb.speed_rad_s) ? fb.speed_rad_s * 1000.0 : 0.0;
  milli = std::fmin(32767.0, std::fmax(-32768.0, milli));
  put_u16(f.data + 4, static_cast<std::uint16_t>(static_cast<std::int16_t>(std::lround(milli))));
  f.data[6] = static_cast<std::uint8_t>(fb.state);
  f.data[7] = fb.fault_bits;
  return f;
}

can_frame make_version_reply(const VersionReply& v) noexcept {
  can_frame f = frame(kVersionReplyBase + v.node, 4);
  f.data[0] = v.protocol_version;
  f.data[1] = v.firmware_major;
  f.data[2] = v.firmware_minor;
  return f;
}

can_frame make_heartbeat(const Heartbeat& h) noexcept {
  can_frame f = frame(kHeartbeatBase + h.node, 1);
  f.data[0] = static_cast<std::uint8_t>(h.state);
  return f;
}

can_frame make_emergency(const Emergency& e) noexcept {
  can_frame f = frame(kEmcyBase + e.node, 8);
  put_u16(f.data, e.error_code);
  f.data[2] = e.fault_bits;
  return f;
}

std::optional<Feedback> parse_feedback(const can_frame& f) noexcept {
  Feedback fb;
  if (!node_id(f, kFeedbackBase, fb.node) || f.can_dlc != 8 || !is_state(f.data[6])) return std::nullopt;
  fb.ticks = static_cast<std::int32_t>(get_u32(f.data));
  fb.speed_rad_s = static_cast<std::int16_t>(get_u16(f.data + 4)) / 1000.0;
  fb.state = static_cast<NodeState>(f.data[6]);
  fb.fault_bits = f.data[7];
  return fb;
}

std::optional<VersionReply> parse_version_reply(const can_frame& f) noexcept {
  VersionReply v;
  if (!node_id(f, kVersionReplyBase, v.node) || f.can_dlc != 4) return std::nullopt;
  v.protocol_version = f.data[0];
  v.firmware_major = f.data[1];
  v.firmware_minor = f.data[2];
  return v;
}

std::optional<Heartbeat> parse_heartbeat(const can_frame& f) noexcept {
  Heartbeat h;
  if (!node_id(f, kHeartbeatBase, h.node) || f.can_dlc != 1 || !is_state(f.data[0])) return std::nullopt;
  h.state = static_cast<NodeState>(f.data[0]);
  return h;
}

std::optional<Emergency> parse_emergency(const can_frame& f) noexcept {
  Emergency e;
  if (!node_id(f, kEmcyBase, e.node) || f.can_dlc != 8) return std::nullopt;
  e.error_code = get_u16(f.data);
  e.fault_bits = f.data[2];
  return e;
}

std::optional<double> parse_setpoint(const can_frame& f, std::uint8_t node) noexcept {
  std::uint8_t n = 0;
  if (!node_id(f, kSetpointBase, n) || n != node || f.can_dlc != 4) return std::nullopt;
  return static_cast<std::int32_t>(get_u32(f.data)) / 1e6;
}

std::optional<NmtCommand> parse_nmt(const can_frame& f, std::uint8_t node) noexcept {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0 || (f.can_id & CAN_SFF_MASK) != kNmtId ||
      f.can_dlc != 2) {
    return std::nullopt;
  }
  if (f.data[1] != 0 && f.data[1] != node) return std::nullopt;
  const std::uint8_t c = f.data[0];
  if (c != 0x01 && c != 0x02 && c != 0x80 && c != 0x81) return std::nullopt;
  return static_cast<NmtCommand>(c);
}

bool is_version_request(const can_frame& f, std::uint8_t node) noexcept {
  std::uint8_t n = 0;
  return node_id(f, kVersionRequestBase, n) && n == node && f.can_dlc == 1 && f.data[0] == 0x01;
}

}  // namespace hal::can
