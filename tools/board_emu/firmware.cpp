#include "tools/board_emu/firmware.hpp"

#include <cmath>

namespace board_emu {

using namespace hal::serial;

void McmFirmware::on_frame(const Frame& f, common::Duration now, std::vector<Frame>& out) {
  if (parse_hello(f)) {
    out.push_back(pack(HelloReply{protocol_version_, BoardKind::mcm, 1, 0}));
  } else if (auto v = parse_wheel_velocity(f)) {
    setpoint_ = {v->left_rad_s, v->right_rad_s};
    last_setpoint_ = now;
    seen_setpoint_ = true;
    tripped_ = false;
    ++setpoints_;
    max_abs_setpoint_ = std::fmax(max_abs_setpoint_, std::fmax(std::fabs(v->left_rad_s), std::fabs(v->right_rad_s)));
  } else if (auto g = parse_pid_gains(f); g && f.type == static_cast<std::uint8_t>(MsgType::set_pid_gains)) {
    gains_ = *g;
    out.push_back(pack(*g, MsgType::pid_gains_ack));
  } else if (auto e = parse_motor_enable(f)) {
    enabled_ = e->enable;
    if (!enabled_) setpoint_ = {0.0, 0.0};
  }
}

bool McmFirmware::tick(common::Duration now) noexcept {
  if (tripped_ || !seen_setpoint_) return false;
  if (now - last_setpoint_ > std::chrono::milliseconds(kWatchdogMs)) {
    tripped_ = true;
    setpoint_ = {0.0, 0.0};
    return true;
  }
  return false;
}

std::array<double, 2> McmFirmware::effective_setpoint_rad_s() const noexcept {
  if (!enabled_ || power_cut_ || tripped_) return {0.0, 0.0};
  return setpoint_;
}

Frame McmFirmware::feedback(common::Duration now, const std::array<std::int64_t, 2>& ticks,
                            const std::array<double, 2>& speed_rad_s) const noexcept {
  EncoderFeedback fb;
  fb.board_time_ms = static_cast<std::uint32_t>(std::chrono::duration_cast<std::chrono::milliseconds>(now).count());
  for (std::size_t i = 0; i < 2; ++i) {
    fb.ticks[i] = static_cast<std::int32_t>(static_cast<std::uint32_t>(ticks[i]));  // the counter wraps
    fb.speed_rad_s[i] = speed_rad_s[i];
  }
  return pack(fb);
}

Frame McmFirmware::status(std::uint32_t rx_bad_frames) const noexcept {
  std::uint16_t bits = 0;
  if (tripped_) bits |= kMcmWatchdogTripped;
  if (power_cut_) bits |= kMcmPowerCut;
  if (!enabled_) bits |= kMcmMotorsDisabled;
  return pack(StatusMsg{bits, static_cast<std::uint16_t>(rx_bad_frames)});
}

void ScmFirmware::on_frame(const Frame& f, common::Duration /*now*/, std::vector<Frame>& out) {
  if (parse_hello(f)) {
    out.push_back(pack(HelloReply{protocol_version_, BoardKind::scm, 1, 0}));
  } else if (f.type == static_cast<std::uint8_t>(MsgType::estop_request) && f.length == 0) {
    estop_flags_ |= kEstopLatched | kEstopByHost;
  } else if (f.type == static_cast<std::uint8_t>(MsgType::estop_reset) && f.length == 0) {
    // A pressed bumper or button keeps the latch: the cause is still there.
    if (inputs_.bumper_bits == 0 && !inputs_.button_pressed) estop_flags_ = 0;
  } else if (auto t = parse_i2c_transfer(f)) {
    I2cResult r;
    r.tag = t->tag;
    if (bus_ == nullptr) {
      r.status = I2cStatus::nack;
    } else {
      auto done = bus_->transfer(t->address, std::span<const std::uint8_t>(t->data.data(), t->write_len),
                                 std::span<std::uint8_t>(r.data.data(), t->read_len));
      if (done) {
        r.read_len = t->read_len;
      } else {
        r.status = done.error().code == "nack" ? I2cStatus::nack : I2cStatus::bus_error;
      }
    }
    out.push_back(pack(r));
  } else if (f.type == static_cast<std::uint8_t>(MsgType::i2c_transfer)) {
    I2cResult r;
    r.tag = f.length > 0 ? f.payload[0] : 0;
    r.status = I2cStatus::bad_request;
    out.push_back(pack(r));
  }
}

void ScmFirmware::update_inputs(const ScmInputs& in) noexcept {
  inputs_ = in;
  if (in.bumper_bits != 0) estop_flags_ |= kEstopLatched | kEstopByBumper;
  if (in.button_pressed) estop_flags_ |= kEstopLatched | kEstopByButton;
}

void ScmFirmware::sensor_frames(std::vector<Frame>& out) const {
  SonarRanges s;
  s.count = static_cast<std::uint8_t>(std::min(inputs_.sonar_count, kMaxBoardSonars));
  for (std::size_t i = 0; i < s.count; ++i) {
    const double m = inputs_.sonar_range_m[i];
    s.range_mm[i] = (!std::isfinite(m) || m >= inputs_.sonar_max_range_m)
                        ? kNoEcho
                        : static_cast<std::uint16_t>(std::lround(std::fmax(0.0, m) * 1000.0));
  }
  out.push_back(pack(s));
  out.push_back(pack(Attitude{inputs_.compass_heading_deg, inputs_.caster_angle_deg}));
  out.push_back(pack(Safety{inputs_.bumper_bits, estop_flags_}));
}

std::optional<Frame> ScmFirmware::power_status() const noexcept {
  if (!inputs_.power.present) return std::nullopt;
  return pack(inputs_.power);
}

Frame ScmFirmware::status(std::uint32_t rx_bad_frames) const noexcept {
  return pack(StatusMsg{0, static_cast<std::uint16_t>(rx_bad_frames)});
}

}  // namespace board_emu
