#pragma once
// The boards' firmware logic as the emulator runs it (hal/serial/PROTOCOL.md):
// what the MCM and SCM answer, the MCM's 200 ms setpoint watchdog, the SCM's
// emergency-stop latch and its I2C pass-through onto an i2c::Bus. No I/O and
// explicit times: the emulator feeds bytes and physics, tests feed frames.

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/clock.hpp"
#include "hal/i2c/bus.hpp"
#include "hal/serial/frame.hpp"
#include "hal/serial/messages.hpp"

namespace board_emu {

using hal::serial::Frame;

class McmFirmware {
 public:
  explicit McmFirmware(std::uint8_t protocol_version = hal::serial::kProtocolVersion) noexcept
      : protocol_version_(protocol_version) {}

  /// Handles one host frame at `now`; replies are appended to `out`.
  void on_frame(const Frame& f, common::Duration now, std::vector<Frame>& out);
  /// Runs the watchdog; true exactly when it trips at this call.
  bool tick(common::Duration now) noexcept;
  /// The setpoints the PID loops track now (zero when disabled, cut or tripped).
  [[nodiscard]] std::array<double, 2> effective_setpoint_rad_s() const noexcept;
  /// The SCM's power relay (emergency stop cuts the motor supply).
  void set_power_cut(bool cut) noexcept { power_cut_ = cut; }
  /// ENCODER_FEEDBACK for the given wheel state.
  [[nodiscard]] Frame feedback(common::Duration now, const std::array<std::int64_t, 2>& ticks,
                               const std::array<double, 2>& speed_rad_s) const noexcept;
  /// STATUS with the current fault bits and `rx_bad_frames`.
  [[nodiscard]] Frame status(std::uint32_t rx_bad_frames) const noexcept;

  [[nodiscard]] bool watchdog_tripped() const noexcept { return tripped_; }
  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  [[nodiscard]] const hal::serial::PidGains& gains() const noexcept { return gains_; }
  /// Setpoint frames accepted since start.
  [[nodiscard]] std::uint32_t setpoints_accepted() const noexcept { return setpoints_; }
  /// Largest |setpoint| ever accepted [rad/s] (tests: nothing corrupt got through).
  [[nodiscard]] double max_abs_setpoint_rad_s() const noexcept { return max_abs_setpoint_; }

 private:
  std::uint8_t protocol_version_;
  bool enabled_ = false;
  bool power_cut_ = false;
  bool tripped_ = false;
  bool seen_setpoint_ = false;
  std::array<double, 2> setpoint_{};
  common::Duration last_setpoint_{0};
  hal::serial::PidGains gains_{2, 0.5, 2.0, 0.0};
  std::uint32_t setpoints_ = 0;
  double max_abs_setpoint_ = 0.0;
};

/// Sensor values the SCM reads from its hardware (the simulator, here).
struct ScmInputs {
  std::size_t sonar_count = 0;
  std::array<double, hal::serial::kMaxBoardSonars> sonar_range_m{};  ///< [m]; >= max_range_m = no echo
  double sonar_max_range_m = 3.0;
  double compass_heading_deg = 0.0;  ///< [deg] (-180, 180]
  double caster_angle_deg = 0.0;     ///< [deg]
  std::uint8_t bumper_bits = 0;
  bool button_pressed = false;       ///< the red emergency button
  hal::serial::PowerStatus power;    ///< the battery monitor (present false: the board has none)
};

class ScmFirmware {
 public:
  /// `expansion` is the SCM's I2C bus (may be null: pass-through NACKs).
  explicit ScmFirmware(hal::i2c::Bus* expansion,
                       std::uint8_t protocol_version = hal::serial::kProtocolVersion) noexcept
      : bus_(expansion), protocol_version_(protocol_version) {}

  void on_frame(const Frame& f, common::Duration now, std::vector<Frame>& out);
  /// Latches the emergency stop on a bumper or the button.
  void update_inputs(const ScmInputs& in) noexcept;
  /// SONAR_RANGES, ATTITUDE and SAFETY (last) for the current inputs.
  void sensor_frames(std::vector<Frame>& out) const;
  [[nodiscard]] Frame status(std::uint32_t rx_bad_frames) const noexcept;
  /// POWER_STATUS for the current inputs; nullopt when the board has no battery monitor.
  [[nodiscard]] std::optional<Frame> power_status() const noexcept;
  /// True while the motor supply is cut.
  [[nodiscard]] bool estop_latched() const noexcept { return (estop_flags_ & hal::serial::kEstopLatched) != 0; }

 private:
  hal::i2c::Bus* bus_;
  std::uint8_t protocol_version_;
  ScmInputs inputs_;
  std::uint8_t estop_flags_ = 0;
};

}  // namespace board_emu
