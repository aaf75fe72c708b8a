#include "hal/serial/mcm.hpp"

namespace hal::serial {

void McmState::on_frame(const Frame& f, common::Duration t) noexcept {
  if (auto fb = parse_encoder_feedback(f)) {
    for (std::size_t i = 0; i < 2; ++i) {
      if (have_base_) {
        // The board's counter wraps at 2^32; the difference in modular
        // arithmetic is right as long as a wheel turns < 2^31 ticks per frame.
        const auto delta = static_cast<std::int32_t>(static_cast<std::uint32_t>(fb->ticks[i]) -
                                                     static_cast<std::uint32_t>(last_raw_[i]));
        ticks[i] += delta;
      }
      last_raw_[i] = fb->ticks[i];
      speed_rad_s[i] = fb->speed_rad_s[i];
    }
    have_base_ = true;
    have_feedback = true;
    last_feedback = t;
  } else if (auto st = parse_status(f)) {
    fault_bits = st->fault_bits;
  } else if (auto g = parse_pid_gains(f); g && f.type == static_cast<std::uint8_t>(MsgType::pid_gains_ack)) {
    gains_ack = g;
  }
}

bool McmState::fresh(common::Duration now, common::Duration timeout) const noexcept {
  return have_feedback && now - last_feedback <= timeout;
}

SerialMcm::SerialMcm(McmConfig config, BoardLink::Opener opener) : config_(std::move(config)) {
  link_ = BoardLink::on_serial(
      "mcm", BoardKind::mcm, config_.device, config_.baud, config_.hello_timeout, std::move(opener),
      [this](const Frame& f, common::Duration t) {
        std::lock_guard lock(mutex_);
        state_.on_frame(f, t);
      },
      [this] {
        {
          std::lock_guard lock(mutex_);
          state_.on_link_up();
        }
        // A board that came back (USB re-plug, reset) has lost its enable and
        // gains: restore them with a zero setpoint, so power returns only
        // with the wheels commanded still; motion needs a new write(). When
        // deactivated (or never activated), say so again, so a board that
        // kept its enable and last setpoint across the drop does not resume
        // them when a frame feeds its watchdog.
        const bool powered = powered_.load();
        if (powered && config_.gains) link_->send(pack(*config_.gains));
        link_->send(pack(WheelVelocity{}));
        link_->send(pack(MotorEnable{powered}));
      });
}

std::uint16_t SerialMcm::fault_bits() const noexcept {
  std::lock_guard lock(mutex_);
  return state_.fault_bits;
}

common::Result<void> SerialMcm::configure() {
  auto r = link_->start();
  if (!r) return std::move(r).error();
  health_.restart(steady_now());
  return {};
}

common::Result<void> SerialMcm::activate() {
  if (config_.gains) link_->send(pack(*config_.gains));
  const bool sent = link_->send(pack(WheelVelocity{})) && link_->send(pack(MotorEnable{true}));
  if (!sent) return common::fail("io", name() + ": cannot write to the board (line down)");
  active_ = true;
  powered_ = true;
  return {};
}

common::Result<void> SerialMcm::deactivate() {
  active_ = false;
  powered_ = false;
  const bool sent = link_->send(pack(WheelVelocity{})) && link_->send(pack(MotorEnable{false}));
  // The board's own watchdog stops the motors within 200 ms even if this is lost.
  if (!sent) return common::fail("io", name() + ": zero setpoint not sent (line down); the board watchdog stops the motors");
  return {};
}

Status SerialMcm::read(common::Duration /*now*/, SensorFrame& out) noexcept {
  const auto t = steady_now();
  const bool up = link_->up();  // once per read: freshness and the status agree
  bool fresh = false;
  {
    std::lock_guard lock(mutex_);
    out.encoder_ticks = state_.ticks;
    out.wheel_speed_rad_s = state_.speed_rad_s;
    // Right after configure() the board has one timeout to send its first data.
    const bool starting = health_.in_grace(t, config_.silence_timeout, state_.have_feedback);
    fresh = up && (starting || state_.fresh(t, config_.silence_timeout));
  }
  // An overcurrent is a board fault; a watchdog trip or a power cut by the
  // emergency stop are states the next setpoint or the reset clears.
  health_.record(fresh, fresh && (fault_bits() & kMcmOvercurrent) == 0, link_->stats().bad_frames);
  // Configured means the line was up (HELLO answered): down now = unplugged.
  if (!up) return Status::deactivate;
  return health_.ok() ? Status::ok : Status::error;
}

Status SerialMcm::write(const WheelCommand& cmd) noexcept {
  if (!powered_) return Status::error;
  const bool sent = link_->send(pack(WheelVelocity{cmd.left_rad_s, cmd.right_rad_s}));
  return sent && health_.ok() ? Status::ok : Status::error;
}

Status SerialMcm::emergency_stop() noexcept {
  const bool sent = link_->send(pack(WheelVelocity{})) && link_->send(pack(MotorEnable{false}));
  powered_ = false;
  return sent ? Status::ok : Status::error;
}

}  // namespace hal::serial

namespace hal::serial {

Status SerialMcm::reset_emergency_stop() noexcept {
  if (!active_) return Status::ok;
  // Power comes back with a zero setpoint: motion needs a new command.
  const bool sent = link_->send(pack(WheelVelocity{})) && link_->send(pack(MotorEnable{true}));
  powered_ = sent;
  return sent ? Status::ok : Status::error;
}

}  // namespace hal::serial
