#include "hal/can/drive_emulator.hpp"

#include <cmath>

namespace hal::can {

DriveEmulator::DriveEmulator(std::uint8_t node, double ticks_per_rad, Sink sink, std::uint8_t protocol_version)
    : node_(node), ticks_per_rad_(ticks_per_rad), sink_(std::move(sink)), protocol_version_(protocol_version) {}

void DriveEmulator::on_frame(const can_frame& f, common::Duration now) {
  if (silent_) return;
  if (auto cmd = parse_nmt(f, node_)) {
    switch (*cmd) {
      case NmtCommand::start: state_ = NodeState::operational; break;
      case NmtCommand::stop: state_ = NodeState::stopped; setpoint_rad_s_ = 0.0; break;
      case NmtCommand::pre_operational: state_ = NodeState::pre_operational; setpoint_rad_s_ = 0.0; break;
      case NmtCommand::reset:
        state_ = NodeState::pre_operational;
        setpoint_rad_s_ = 0.0;
        fault_bits_ = 0;
        emit(make_heartbeat(Heartbeat{node_, NodeState::boot_up}));
        break;
    }
    emit(make_heartbeat(Heartbeat{node_, state_}));
    return;
  }
  if (is_version_request(f, node_)) {
    emit(make_version_reply(VersionReply{node_, protocol_version_, 1, 0}));
    return;
  }
  if (auto sp = parse_setpoint(f, node_)) {
    last_setpoint_ = now;
    if (state_ != NodeState::operational) return;  // only an operational drive moves
    setpoint_rad_s_ = *sp;
    if ((fault_bits_ & kFaultWatchdog) != 0) {
      fault_bits_ = static_cast<std::uint8_t>(fault_bits_ & ~kFaultWatchdog);
      emit(make_emergency(Emergency{node_, 0x0000, fault_bits_}));
    }
  }
}

void DriveEmulator::step(common::Duration now) {
  if (!started_) {
    started_ = true;
    last_step_ = now;
    last_setpoint_ = now;
    next_feedback_ = now;
    next_heartbeat_ = now;
  }
  if (state_ == NodeState::operational && now - last_setpoint_ > std::chrono::milliseconds(kCanWatchdogMs) &&
      (fault_bits_ & kFaultWatchdog) == 0) {
    setpoint_rad_s_ = 0.0;
    fault_bits_ |= kFaultWatchdog;
    emit(make_emergency(Emergency{node_, 0x8130, fault_bits_}));  // 0x8130: heartbeat/lifeguard error in CiA 301
  }
  const double dt = common::to_seconds(now - last_step_);
  last_step_ = now;
  if (dt > 0.0) {
    const double target = state_ == NodeState::operational ? setpoint_rad_s_ : 0.0;
    const double alpha = 1.0 - std::exp(-dt / 0.05);
    speed_rad_s_ += (target - speed_rad_s_) * alpha;
    position_rad_ += speed_rad_s_ * dt;
  }
  if (now >= next_feedback_) {
    const double ticks = std::fmod(position_rad_ * ticks_per_rad_, 4294967296.0);
    const auto raw = static_cast<std::int32_t>(static_cast<std::uint32_t>(static_cast<std::int64_t>(std::llround(ticks))));
    emit(make_feedback(Feedback{node_, raw, speed_rad_s_, state_, fault_bits_}));
    next_feedback_ = now + std::chrono::milliseconds(10);
  }
  if (now >= next_heartbeat_) {
    emit(make_heartbeat(Heartbeat{node_, state_}));
    next_heartbeat_ = now + std::chrono::milliseconds(100);
  }
}

}  // namespace hal::can
