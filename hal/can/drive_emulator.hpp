#pragma once
// A small CAN wheel drive as its firmware would behave (hal/can/PROTOCOL.md):
// NMT state machine, version reply, velocity setpoints honoured only when
// operational, the 200 ms setpoint watchdog, feedback every 10 ms, heartbeat
// every 100 ms, and a first-order wheel (time constant 50 ms). Time is
// explicit, so tests run it without real waiting; the frames it emits go to
// a sink (a socket in tests, a vector in unit tests).

#include <cstdint>
#include <functional>

#include "common/clock.hpp"
#include "hal/can/protocol.hpp"

namespace hal::can {

class DriveEmulator {
 public:
  using Sink = std::function<void(const can_frame&)>;
  DriveEmulator(std::uint8_t node, double ticks_per_rad, Sink sink, std::uint8_t protocol_version = kCanProtocolVersion);

  /// Handles one frame from the bus at time `now`.
  void on_frame(const can_frame& f, common::Duration now);
  /// Advances the wheel to `now` and emits periodic frames that are due.
  void step(common::Duration now);

  [[nodiscard]] NodeState state() const noexcept { return state_; }
  [[nodiscard]] double setpoint_rad_s() const noexcept { return setpoint_rad_s_; }
  [[nodiscard]] double speed_rad_s() const noexcept { return speed_rad_s_; }
  [[nodiscard]] std::uint8_t fault_bits() const noexcept { return fault_bits_; }
  /// Stops answering anything (a drive losing power / a cut cable).
  void set_silent(bool silent) noexcept { silent_ = silent; }

 private:
  void emit(const can_frame& f) { if (!silent_) sink_(f); }

  std::uint8_t node_;
  double ticks_per_rad_;
  Sink sink_;
  std::uint8_t protocol_version_;
  NodeState state_ = NodeState::pre_operational;
  double setpoint_rad_s_ = 0.0;
  double speed_rad_s_ = 0.0;
  double position_rad_ = 0.0;
  std::uint8_t fault_bits_ = 0;
  bool silent_ = false;
  bool started_ = false;
  common::Duration last_step_{0};
  common::Duration last_setpoint_{0};
  common::Duration next_feedback_{0};
  common::Duration next_heartbeat_{0};
};

}  // namespace hal::can
