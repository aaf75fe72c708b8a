#pragma once
// The emulator core: both boards' firmware on byte streams (a pty master in
// board-emu, a socketpair in tests), the robot's physics behind a Plant, and
// the fault injector (bit errors, delay, silence). pump(now) does one pass;
// the caller owns the clock and the descriptors' lifetimes.

#include <deque>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hal/i2c/sim_bus.hpp"
#include "hal/serial/serial_port.hpp"
#include "tools/board_emu/firmware.hpp"

namespace board_emu {

/// The robot's physics as the boards see it.
class Plant {
 public:
  virtual ~Plant() = default;
  /// Advances by dt with the MCM's effective wheel setpoints [rad/s].
  virtual void step(common::Duration dt, const std::array<double, 2>& wheel_setpoint_rad_s) = 0;
  [[nodiscard]] virtual std::array<double, 2> wheel_speed_rad_s() const = 0;
  [[nodiscard]] virtual std::array<std::int64_t, 2> encoder_ticks() const = 0;
  /// Sonars, compass, caster, bumpers as of now.
  [[nodiscard]] virtual ScmInputs sensors() const = 0;
};

/// A plant without a world: first-order wheels (time constant 50 ms),
/// unicycle pose, sonars reading a fixed range. For tests of the links.
class KinematicPlant final : public Plant {
 public:
  explicit KinematicPlant(std::size_t sonar_count = 7, double ticks_per_rad = 2048 / 6.283185307179586)
      : sonar_count_(sonar_count), ticks_per_rad_(ticks_per_rad) {}
  void step(common::Duration dt, const std::array<double, 2>& wheel_setpoint_rad_s) override;
  [[nodiscard]] std::array<double, 2> wheel_speed_rad_s() const override { return speed_; }
  [[nodiscard]] std::array<std::int64_t, 2> encoder_ticks() const override;
  [[nodiscard]] ScmInputs sensors() const override;
  /// Sets every sonar's range [m] and the bumper bits.
  double sonar_range_m = 2.0;
  std::uint8_t bumper_bits = 0;

 private:
  std::size_t sonar_count_;
  double ticks_per_rad_;
  std::array<double, 2> speed_{};
  std::array<double, 2> angle_rad_{};
  double heading_deg_ = 0.0;
};

/// Faults injected on a board's line.
struct FaultOptions {
  double bit_error_rate = 0.0;   ///< probability per bit, both directions
  int delay_ms = 0;              ///< added latency per direction
  double silence_after_s = -1;   ///< line goes dead (both ways) at this time; < 0 = never
  double silence_for_s = 0.0;    ///< ... for this long
  std::uint64_t seed = 1;
};

/// One event the emulator reports (watchdog trips, silences, ...).
struct Event {
  double t_s = 0.0;
  std::string what;
};

class BoardEmulator {
 public:
  BoardEmulator(Plant& plant, FaultOptions faults, std::uint8_t mcm_protocol_version = hal::serial::kProtocolVersion,
                std::uint8_t scm_protocol_version = hal::serial::kProtocolVersion);

  /// Connects a board's line (replacing any earlier one: a replug).
  void attach(hal::serial::BoardKind board, hal::serial::Fd fd);
  /// Disconnects a board's line (an unplug): its fd is closed.
  void detach(hal::serial::BoardKind board);
  /// The file descriptors to poll (-1 when detached), MCM then SCM.
  [[nodiscard]] std::array<int, 2> fds() const noexcept;
  /// Reads input, runs firmware and physics up to `now`, writes output.
  void pump(common::Duration now);

  /// Events since the last call (the caller prints or checks them).
  std::vector<Event> take_events();
  [[nodiscard]] const McmFirmware& mcm() const noexcept { return mcm_; }
  [[nodiscard]] const ScmFirmware& scm() const noexcept { return scm_; }
  /// Frames the boards' decoders dropped (bad CRC or length).
  [[nodiscard]] std::uint32_t rx_bad_frames(hal::serial::BoardKind board) const noexcept;
  /// The SCM's expansion bus: a CMPS12 at 0x60 (the compass), an SRF08 at
  /// 0x70 (fed with sonar 3, or the middle one) and an INA226 at 0x40 with a
  /// 2 mOhm shunt (fed with the plant's battery, when it has one) are on it.
  [[nodiscard]] hal::i2c::SimBus& expansion_bus() noexcept { return bus_; }

 private:
  struct Line {
    hal::serial::Fd fd;
    hal::serial::Decoder decoder;
    std::deque<std::pair<common::Duration, std::vector<std::uint8_t>>> inbox;   // delayed input
    std::deque<std::pair<common::Duration, std::vector<std::uint8_t>>> outbox;  // delayed output
  };
  Line& line(hal::serial::BoardKind b) noexcept { return b == hal::serial::BoardKind::mcm ? mcm_line_ : scm_line_; }
  void corrupt(std::vector<std::uint8_t>& bytes);
  [[nodiscard]] bool silent(common::Duration now) const noexcept;
  void send(Line& l, const Frame& f, common::Duration now);
  void service(Line& l, hal::serial::BoardKind b, common::Duration now);
  void event(common::Duration now, std::string what);

  Plant& plant_;
  FaultOptions faults_;
  McmFirmware mcm_;
  hal::i2c::SimBus bus_;
  std::shared_ptr<hal::i2c::SimCmps> compass_chip_;
  std::shared_ptr<hal::i2c::SimSrf08> ranger_chip_;
  std::shared_ptr<hal::i2c::SimIna226> power_chip_;
  ScmFirmware scm_;
  Line mcm_line_;
  Line scm_line_;
  std::mt19937_64 rng_;
  std::vector<Event> events_;
  bool started_ = false;
  bool was_silent_ = false;
  std::uint8_t last_bumpers_ = 0;
  common::Duration last_physics_{0};
  common::Duration next_feedback_{0};
  common::Duration next_sensors_{0};
  common::Duration next_status_{0};
};

}  // namespace board_emu
