#pragma once
// The Software Interface of the paper (section 2.2): the API that isolates
// the hardware, so the levels above never change when the hardware does.
// Backends live in sibling folders with the same shape (hal/fake, hal/sim,
// later hal/serial, hal/i2c, hal/can) and never leak into the layers above.
//
// Lifecycle (the contract, as in ros2_control's SystemInterface):
//
//   unconfigured --configure()--> inactive --activate()--> active
//        ^                           |  ^                     |
//        +--------(destructor)-------+  +----deactivate()-----+
//   any --(fatal error in a cyclic call)--> the call returns Status::error;
//   the owner must deactivate(); a failed configure() leaves unconfigured.
//   active --(cyclic call returns Status::deactivate)--> inactive: the
//   backend found it cannot go on (device unplugged) and has already
//   deactivated itself (zero commanded, power off, state() == inactive);
//   writes are refused until the owner's reset calls activate() again.
//
//   configure()  opens the buses/devices and checks board protocol versions.
//   activate()   powers the motors up with zero setpoints.
//   deactivate() commands zero to every wheel and disables motor power.
//
// The cyclic calls read() / write() / emergency_stop() are small, never
// throw and never allocate; they return a Status.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "common/result.hpp"

namespace hal {

/// Fixed capacities keep SensorFrame a flat value (no allocation per tick).
inline constexpr std::size_t kMaxSonars = 16;
inline constexpr std::size_t kMaxExtraSensors = 16;
inline constexpr std::size_t kWheelCount = 2;  // index 0 = left, 1 = right

/// Outcome of a cyclic call.
enum class Status : std::uint8_t {
  ok,          ///< done
  error,       ///< the call failed (board silent, bad frames): stop the robot
  deactivate,  ///< the backend asks to be deactivated (e.g. device unplugged)
};

/// Lifecycle state of a Robot (see the diagram above).
enum class State : std::uint8_t { unconfigured, inactive, active };

/// One ultrasonic ranger, mounted on the body edge.
struct SonarSpec {
  double angle_deg = 0.0;        ///< [deg] mounting direction, 0 = straight ahead, CCW positive
  double half_angle_deg = 15.0;  ///< [deg] half of the beam cone
  double min_range_m = 0.10;     ///< [m] closer echoes read as min_range_m
  double max_range_m = 3.00;     ///< [m] no echo reads as max_range_m
};

/// A sensor added on the expansion bus (the paper's I2C interface).
struct ExtraSensorSpec {
  std::string name;  ///< e.g. "srf08_rear"
  std::string unit;  ///< e.g. "m", "deg"
};

/// What the layers above may know about the robot's body and sensors.
struct RobotDescription {
  double mass_kg = 40.0;               ///< [kg]
  double body_radius_m = 0.25;         ///< [m] the paper's robot is 50 cm across
  double wheel_radius_m = 0.08;        ///< [m]
  double wheel_base_m = 0.40;          ///< [m] distance between the wheel contact points
  double max_wheel_speed_rad_s = 8.0;  ///< [rad/s] motor limit at the wheel
  std::uint32_t encoder_ticks_per_rev = 2048;  ///< [ticks/rev] at the wheel
  double sonar_ping_interval_s = 0.01;  ///< [s] sonars fire one after another at this interval
  /// Default: the paper's 7 front sonars at -90..90 degrees.
  std::vector<SonarSpec> sonars = {{-90}, {-60}, {-30}, {0}, {30}, {60}, {90}};
  std::vector<ExtraSensorSpec> extra_sensors;  ///< expansion sensors, in SensorFrame::extra order
  bool has_compass = true;
  bool has_caster_sensor = true;
};

/// Health of the boards behind the backend.
struct BoardHealth {
  bool motor_board_ok = true;     ///< the MCM answers
  bool sensor_board_ok = true;    ///< the SCM answers
  std::uint32_t bad_frames = 0;   ///< frames dropped (bad CRC, bad length) since configure
  std::uint32_t timeouts = 0;     ///< board silences since configure
};

/// Ground-truth pose, from simulated backends only.
struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;  ///< 0 along +x, counter-clockwise positive
};

/// The energy system as the backend measures it (sim battery model, the
/// SCM's POWER_STATUS frame, an INA226 on the I2C bus). `present` false =
/// this robot has no battery sensor, and the other fields mean nothing;
/// present but NaN = the sensor is there and its value is missing (a fault
/// the power monitor reports, never read as zero).
struct BatteryState {
  bool present = false;
  double voltage_v = 0.0;        ///< [V] at the pack terminals
  double current_a = 0.0;        ///< [A] out of the pack, discharge positive
  double charge_fraction = 0.0;  ///< [1] remaining charge / rated capacity, 0..1
  std::optional<double> temperature_c;  ///< [degC] where the sensor measures it
};

/// One reading of every sensor, as of time t.
struct SensorFrame {
  common::Duration t{0};  ///< [ns] clock time the frame was read at
  std::size_t sonar_count = 0;
  std::array<double, kMaxSonars> sonar_range_m{};  ///< [m], in RobotDescription::sonars order
  double compass_heading_deg = 0.0;  ///< [deg] in (-180, 180], 0 along world +x, CCW positive
  double caster_angle_deg = 0.0;     ///< [deg] caster swivel, 0 = trailing straight
  std::array<std::int64_t, kWheelCount> encoder_ticks{};  ///< [ticks] cumulative
  std::array<double, kWheelCount> wheel_speed_rad_s{};    ///< [rad/s] measured by the MCM
  std::uint8_t bumper_bits = 0;  ///< bit i set = bumper segment i pressed
  bool estop = false;            ///< the SCM has cut motor power (bumper or button), latched
  BoardHealth health;
  std::size_t extra_count = 0;
  std::array<double, kMaxExtraSensors> extra{};  ///< expansion sensors, RobotDescription::extra_sensors order
  std::optional<Pose2D> truth;  ///< ground truth, simulated backends only
  BatteryState battery;         ///< the energy system, when the backend measures it
};

/// Wheel angular velocity setpoints for the MCM's PID loops.
struct WheelCommand {
  double left_rad_s = 0.0;   ///< [rad/s]
  double right_rad_s = 0.0;  ///< [rad/s]
};

/// A robot's hardware behind the paper's API. Not copyable or movable: one
/// owner per device. Not thread-safe: only the control thread calls it.
class Robot {
 public:
  Robot() = default;
  virtual ~Robot() = default;
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;
  Robot(Robot&&) = delete;
  Robot& operator=(Robot&&) = delete;

  /// Static facts about the body and sensors (valid before configure()).
  [[nodiscard]] virtual const RobotDescription& description() const noexcept = 0;

  /// unconfigured -> inactive. Opens devices; errors name the device.
  common::Result<void> configure();
  /// inactive -> active. Motors powered with zero setpoints.
  common::Result<void> activate();
  /// active -> inactive. Commands zero to every wheel, then disables power.
  common::Result<void> deactivate();
  /// Current lifecycle state.
  [[nodiscard]] State state() const noexcept { return state_; }

  /// Reads every sensor as of `now` (simulated backends advance to `now`).
  [[nodiscard]] virtual Status read(common::Duration now, SensorFrame& out) noexcept = 0;
  /// Sends wheel setpoints; ignored (Status::error) unless active.
  [[nodiscard]] virtual Status write(const WheelCommand& cmd) noexcept = 0;
  /// Cuts motor power at once (latched in the board until reset).
  [[nodiscard]] virtual Status emergency_stop() noexcept = 0;
  /// Clears a latched emergency stop (bumper or software); wheels stay at zero.
  [[nodiscard]] virtual Status reset_emergency_stop() noexcept = 0;

 protected:
  /// Backend hooks behind the lifecycle calls; the base class checks states.
  virtual common::Result<void> on_configure() = 0;
  virtual common::Result<void> on_activate() = 0;
  virtual common::Result<void> on_deactivate() = 0;

  /// For a cyclic call that finds the backend cannot go on: deactivates it
  /// (on_deactivate(), state inactive) when active and returns
  /// Status::deactivate, so the contract above holds for every backend.
  /// Never throws; an on_deactivate() error is dropped (the boards' own
  /// watchdogs stop the motors when the zero cannot be sent).
  [[nodiscard]] Status deactivate_after_fault() noexcept;

 private:
  State state_ = State::unconfigured;
};

/// Name of a state, for logs and errors.
[[nodiscard]] const char* to_string(State s) noexcept;

}  // namespace hal
