#pragma once
// The simulated robot: the paper's differential-drive body (section 2.1) in a
// World, with the motor board (MCM: two PID wheel-velocity loops at a high
// internal rate driving DC motors with torque and speed limits) and the
// sensor board (SCM: sequentially fired sonars, compass, caster angle,
// encoders, bumpers, the latched emergency stop).
//
// Pure and deterministic: time only moves in advance_to()/step(), all noise
// comes from one seeded generator drawn in a fixed order, so the same seed,
// options and calls give the same trace bit for bit. Nothing here knows about
// sockets, threads, files or the HAL; hal::SimRobot adapts this class to
// hal::Robot and board emulators can drive it directly.
//
// Timing model. Physics runs in fixed substeps of 1/physics_rate_hz. Each
// substep: the MCM (every pid_period) measures each wheel's speed from its
// encoder over a short window and updates its PID; motors produce torque;
// the body moves (collisions block it); then the SCM fires the next sonar
// when a ping is due and samples compass and caster when due. Sensor values
// hold between their updates. advance_to(t) runs every substep that ends at
// or before t.

#include <array>
#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "sim/battery.hpp"
#include "sim/geometry.hpp"
#include "sim/world.hpp"

namespace sim {

/// Fixed capacity of the sonar arrays (matches hal::kMaxSonars).
inline constexpr std::size_t kMaxSonars = 16;
/// Wheel indices.
inline constexpr std::size_t kLeft = 0;   ///< index of the left wheel
inline constexpr std::size_t kRight = 1;  ///< index of the right wheel

/// One ultrasonic ranger on the body edge.
struct SonarSpec {
  double angle_deg = 0.0;        ///< [deg] mounting direction relative to the heading, CCW positive
  double half_angle_deg = 15.0;  ///< [deg] half of the beam cone, in (0, 90)
  double min_range_m = 0.10;     ///< [m] closer echoes read as this
  double max_range_m = 3.00;     ///< [m] no echo reads as this
  /// [deg] a flat surface struck farther than this from its normal sends
  /// the echo away (reads max) under the echo model (EchoOptions); 0 = the
  /// sensor model's default, EchoOptions::critical_angle_deg.
  double critical_angle_deg = 0.0;
};

/// The body and its sensor layout (hal::RobotDescription maps onto this).
struct BodySpec {
  double mass_kg = 40.0;               ///< [kg]
  double body_radius_m = 0.25;         ///< [m] round body, 50 cm across
  double wheel_radius_m = 0.08;        ///< [m]
  double wheel_base_m = 0.40;          ///< [m] between the wheel contact points, < 2 * body radius
  double max_wheel_speed_rad_s = 8.0;  ///< [rad/s] setpoints are clamped to +-this
  std::uint32_t encoder_ticks_per_rev = 2048;  ///< [ticks/rev] at the wheel
  double sonar_ping_interval_s = 0.01;  ///< [s] one sonar fires every interval, in order
  std::vector<SonarSpec> sonars = {{-90}, {-60}, {-30}, {0}, {30}, {60}, {90}};  ///< at most kMaxSonars
};

/// DC motor with gearbox, as seen at the wheel. Torque at duty u in [-1,1]:
/// stall_torque * (u - speed / no_load_speed), limited to +-max_torque (the
/// driver's current limit). u = 0 with power on or off shorts the winding
/// (dynamic braking), which is how the emergency stop halts the robot.
struct MotorOptions {
  double stall_torque_nm = 6.0;        ///< [N m] at the wheel, full duty, standstill
  double no_load_speed_rad_s = 10.0;   ///< [rad/s] at the wheel, full duty, no load
  double max_torque_nm = 3.0;          ///< [N m] current limit
  double rotor_inertia_kg_m2 = 0.01;   ///< [kg m^2] motor + gearbox + wheel, reflected to the wheel
};

/// The MCM's wheel-velocity PID (per wheel; output is the motor duty).
struct PidOptions {
  double rate_hz = 1000.0;   ///< [Hz] loop rate; physics_rate_hz must be a multiple of it
  double kp = 0.5;           ///< [duty per rad/s]
  double ki = 4.0;           ///< [duty per rad]
  double kd = 0.0;           ///< [duty s per rad/s^2] on the measurement
  double speed_window_s = 0.02;  ///< [s] the speed is ticks counted over this window
};

/// Sensor noise (each scaled by the noise scale; 0 = exact geometry).
struct NoiseOptions {
  double sonar_sigma_m = 0.01;            ///< [m] Gaussian noise, constant part
  double sonar_sigma_fraction = 0.01;     ///< [1] Gaussian noise, part proportional to the range
  double sonar_dropout_probability = 0.02;  ///< [1] chance a ping loses its echo (reads max range)
  double compass_sigma_deg = 1.0;         ///< [deg] Gaussian compass noise
  double caster_sigma_deg = 0.5;          ///< [deg] Gaussian caster angle sensor noise
};

/// How the real wheels differ from the nominal geometry in BodySpec (and so
/// in the robot description obms computes odometry with): the two classic
/// systematic odometry errors (Borenstein and Feng's UMBmark: unequal wheel
/// diameters, an uncertain effective wheel base). Fractions of the nominal
/// value, e.g. 0.005 = 0.5 % larger. Not scaled by noise_scale: they are
/// calibration errors, not noise. All 0 (the default) = the wheels are
/// exactly as described, so encoder odometry errs only by tick quantisation.
struct WheelErrorOptions {
  double left_radius_fraction = 0.0;   ///< [1] true left radius = nominal * (1 + this)
  double right_radius_fraction = 0.0;  ///< [1] true right radius = nominal * (1 + this)
  double base_fraction = 0.0;          ///< [1] true wheel base = nominal * (1 + this)
};

/// How a sonar's echo depends on what it strikes (sim/README.md, "Echoes").
/// Off by default: the sonar reads the nearest point in its cone whatever
/// the surface's angle. On: a flat wall echoes only when the beam meets it
/// within the critical angle of its normal (the sound that returns travels
/// along the normal) and then reads the perpendicular distance; a concave
/// corner (two walls meeting) returns sound from any angle, so it echoes
/// when it lies in the cone; a free wall end or a convex corner diffracts a
/// weak echo heard only within edge_range_m. Off whenever noise_scale is 0.
struct EchoOptions {
  bool enabled = false;              ///< the angle-dependent model instead of the nearest point in the cone
  /// [deg] SRF08 default: half the 55 deg width of its beam at -6 dB (the
  /// maker's beam pattern), the farthest off-axis a normal can lie and
  /// still carry a detectable echo back.
  double critical_angle_deg = 27.5;
  double edge_range_m = 1.0;         ///< [m] diffracted echoes from edges are heard only this close
  /// [1] chance per ping that the sonar hears the previous sonar's echo
  /// (fired one ping interval earlier) when that arrives before its own;
  /// it then reads short by the distance sound travels in that interval.
  double crosstalk_probability = 0.0;
};

/// The tyres' grip on the floor. Each drive wheel pushes the body with at
/// most friction x its share of the weight; a motor torque beyond that
/// spins (or locks) the wheel, the wheel slips, and the encoders count
/// rotation the body did not make. A world's "friction" and "floors" keys
/// override friction_coefficient where they apply.
struct TractionOptions {
  double friction_coefficient = 0.0;  ///< [1] 0 = no limit: wheels roll without slip (the default)
  double drive_load_fraction = 0.75;  ///< [1] share of the weight on the two drive wheels (the rest on the caster)
};

/// The "realistic sensors" setting ([hal.sim] realistic = true): the echo
/// model with cross-talk and a traction limit at these documented values.
/// A world's own friction and magnetic zones apply with or without it.
inline constexpr double kRealisticCrosstalkProbability = 0.05;
inline constexpr double kRealisticFrictionCoefficient = 0.2;

/// Everything about the simulation that is not the body or the world.
struct SimOptions {
  double physics_rate_hz = 1000.0;   ///< [Hz] fixed substep rate
  MotorOptions motor;  ///< both drive motors
  PidOptions pid;      ///< both MCM wheel loops
  NoiseOptions noise;  ///< sensor noise at scale 1
  WheelErrorOptions wheel_error;  ///< the real wheels against the nominal geometry
  EchoOptions echo;               ///< angle-dependent sonar echoes, cross-talk
  TractionOptions traction;       ///< wheel slip
  BatteryOptions battery;         ///< the pack and its loads (sim/battery.hpp); never changes the dynamics
  double noise_scale = 1.0;          ///< multiplies every noise; 0 = exact
  double body_inertia_kg_m2 = 1.25;  ///< [kg m^2] about the vertical axis (uniform 40 kg disc of 0.25 m)
  double rolling_resistance = 0.015; ///< [1] rolling resistance coefficient (force / weight)
  double caster_offset_m = 0.18;     ///< [m] caster pivot behind the wheel axle
  double caster_trail_m = 0.04;      ///< [m] caster wheel behind its pivot
  double scm_sample_period_s = 0.01; ///< [s] compass and caster sampled this often
  std::uint8_t bumper_count = 8;     ///< 1..8 equal bumper segments around the body, bit 0 centred ahead, CCW
  double contact_margin_m = 0.002;   ///< [m] a bumper reads pressed within this gap of an obstacle
};

/// Turns on every "realistic sensors" effect at its documented default:
/// the echo model (critical angle 27.5 deg, edges within 1 m), cross-talk
/// (kRealisticCrosstalkProbability) and the traction limit
/// (kRealisticFrictionCoefficient). Leaves the noise and the rest alone.
void make_realistic(SimOptions& options) noexcept;

/// The sensor board's and motor board's view, as of the last substep.
struct SensorState {
  std::size_t sonar_count = 0;  ///< entries used in the sonar arrays (BodySpec::sonars order)
  std::array<double, kMaxSonars> sonar_range_m{};      ///< [m] last ping of each sonar
  std::array<std::uint64_t, kMaxSonars> sonar_pings{};  ///< pings fired per sonar (changes when a value is new)
  double compass_heading_deg = 0.0;  ///< [deg] (-180, 180], 0 along +x, CCW positive
  double caster_angle_deg = 0.0;     ///< [deg] (-180, 180], 0 = trailing straight behind, CCW positive
  std::array<std::int64_t, 2> encoder_ticks{};     ///< [ticks] cumulative, forward positive
  std::array<double, 2> wheel_speed_rad_s{};       ///< [rad/s] the MCM's measured speed
  std::uint8_t bumper_bits = 0;  ///< bit i = segment i touches an obstacle
  bool estop = false;            ///< emergency stop latched (motor power cut)
  bool motor_power = false;      ///< motors enabled (power on and no estop)
  bool battery_present = false;  ///< a battery is simulated (BatteryOptions::enabled)
  BatteryReading battery;        ///< the pack as of the last substep (when present)
};

/// Why the emergency stop latched.
enum class EstopCause : std::uint8_t { none, collision, command };

/// The simulated robot in its world. Movable, not copyable (one robot).
class Simulation {
 public:
  /// Validates body and options, places the robot at world.starts[0] with
  /// motor power off. Errors (code "bad_sim_options") name the field.
  static common::Result<Simulation> create(World world, BodySpec body, SimOptions options, std::uint64_t seed);

  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;
  Simulation(Simulation&&) noexcept = default;
  Simulation& operator=(Simulation&&) noexcept = default;
  ~Simulation() = default;

  /// Puts the robot at `pose`, at rest: setpoints and PID reset, estop
  /// cleared, caster trailing, every sonar fired once and compass sampled.
  /// Fails (code "collision") when the body would overlap an obstacle.
  /// Time and encoder counts continue.
  common::Result<void> place(const Pose& pose);

  /// Wheel velocity setpoints [rad/s], clamped to +-max_wheel_speed_rad_s
  /// (non-finite values read as 0). They act only while motor power is on.
  void set_wheel_setpoints(double left_rad_s, double right_rad_s) noexcept;
  /// Switches motor power (the lifecycle's activate/deactivate). Turning it
  /// off zeroes the setpoints.
  void set_motor_power(bool on) noexcept;
  /// Latches the emergency stop: motor power cut, setpoints zeroed.
  void emergency_stop() noexcept;
  /// Clears the latched emergency stop; setpoints stay zero.
  void reset_emergency_stop() noexcept;

  /// Runs every substep that ends at or before t (t in the past: nothing).
  void advance_to(common::Duration t) noexcept;
  /// Runs one substep.
  void step() noexcept;

  /// Simulated time since creation [ns].
  [[nodiscard]] common::Duration time() const noexcept { return time_; }
  /// Length of a substep [ns].
  [[nodiscard]] common::Duration substep() const noexcept { return substep_; }
  /// The sensors, as of time().
  [[nodiscard]] const SensorState& sensors() const noexcept { return sensors_; }
  /// Ground-truth pose.
  [[nodiscard]] const Pose& pose() const noexcept { return pose_; }
  /// Ground-truth forward speed [m/s] and turn rate [rad/s].
  [[nodiscard]] double linear_speed_m_s() const noexcept { return v_m_s_; }
  /// See linear_speed_m_s().
  [[nodiscard]] double angular_speed_rad_s() const noexcept { return w_rad_s_; }
  /// Ground-truth wheel angular velocities [rad/s] (left, right).
  [[nodiscard]] std::array<double, 2> true_wheel_speed_rad_s() const noexcept;
  /// [m] the wheels' real radii {left, right} and base (WheelErrorOptions).
  [[nodiscard]] std::array<double, 2> true_wheel_radius_m() const noexcept;
  [[nodiscard]] double true_wheel_base_m() const noexcept;
  /// Current (clamped) setpoints [rad/s] (left, right).
  [[nodiscard]] std::array<double, 2> setpoints_rad_s() const noexcept { return setpoint_rad_s_; }
  /// Why the estop latched last (none when clear).
  [[nodiscard]] EstopCause estop_cause() const noexcept { return estop_cause_; }
  /// Substeps in which a wheel slipped on the floor (traction limit).
  [[nodiscard]] std::uint64_t slip_substeps() const noexcept { return slip_substeps_; }
  /// The battery pack (its options and reading; sensors().battery is the same reading).
  [[nodiscard]] const Battery& battery() const noexcept { return battery_; }
  /// Sets the pack's charge (a swap or a charge), clamped to [0, 1].
  void set_battery_charge(double fraction) noexcept;
  /// Number of substeps in which the body was blocked by an obstacle.
  [[nodiscard]] std::uint64_t collision_count() const noexcept { return collisions_; }

  /// Scales every sensor noise (0 = exact geometry); negative reads as 0.
  void set_noise_scale(double scale) noexcept;
  /// The current noise scale.
  [[nodiscard]] double noise_scale() const noexcept { return options_.noise_scale; }
  /// Restarts the noise generator from `seed`.
  void reseed(std::uint64_t seed) noexcept;

  /// The world, body and options the simulation was created with (noise_scale current).
  [[nodiscard]] const World& world() const noexcept { return world_; }
  /// See world().
  [[nodiscard]] const BodySpec& body() const noexcept { return body_; }
  /// See world().
  [[nodiscard]] const SimOptions& options() const noexcept { return options_; }

 private:
  Simulation(World world, BodySpec body, SimOptions options, std::uint64_t seed);
  void fire_sonar(std::size_t i) noexcept;
  void sample_scm() noexcept;
  void update_bumpers() noexcept;
  void move_body(double dt) noexcept;
  double gaussian(double sigma) noexcept;
  void step_with_traction(const std::array<double, 2>& r_w, double half_base, double dt) noexcept;

  World world_;
  BodySpec body_;
  SimOptions options_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};

  common::Duration time_{0};
  common::Duration substep_{0};
  double dt_s_ = 0.0;
  std::uint64_t substep_count_ = 0;
  std::uint64_t pid_every_ = 1;     // substeps per PID update
  std::uint64_t ping_every_ = 1;    // substeps per sonar ping
  std::uint64_t scm_every_ = 1;     // substeps per compass/caster sample
  std::size_t next_sonar_ = 0;

  Pose pose_;
  double v_m_s_ = 0.0;
  double w_rad_s_ = 0.0;
  double caster_rad_ = 0.0;
  std::array<double, 2> wheel_angle_rad_{};
  std::array<double, 2> setpoint_rad_s_{};
  std::array<double, 2> duty_{};
  std::array<double, 2> integral_{};
  std::array<double, 2> prev_measured_{};
  // Encoder history for the MCM's speed measurement: a ring of tick counts,
  // one per PID update, sized once at creation.
  std::vector<std::array<std::int64_t, 2>> tick_history_;
  std::size_t history_pos_ = 0;
  std::size_t history_filled_ = 0;

  // Traction limit: the wheels' own angular speeds (true rotation) and
  // whether each is gripping; unused (the no-slip model) without a limit.
  bool traction_limited_ = false;
  std::array<double, 2> wheel_rad_s_{};
  std::array<bool, 2> slipping_{};
  std::uint64_t slip_substeps_ = 0;
  // Cross-talk: the previous ping's sonar and its echo distance.
  std::size_t last_pinged_ = kMaxSonars;
  double last_echo_m_ = 0.0;

  // The pack and the motor torque of this substep (for its load).
  Battery battery_;
  std::array<double, 2> motor_torque_nm_{};

  bool power_ = false;
  EstopCause estop_cause_ = EstopCause::none;
  std::uint64_t collisions_ = 0;
  SensorState sensors_;
};

/// Exact sonar geometry (no noise): distance from sonar `spec` on a body of
/// `body_radius_m` at `pose` to the nearest obstacle point in its cone,
/// clipped to [min, max] (max when nothing is in range).
[[nodiscard]] double exact_sonar_range(const World& world, const Pose& pose, double body_radius_m,
                                       const SonarSpec& spec) noexcept;
/// The angle-dependent echo (EchoOptions, no noise): what sonar `spec`
/// hears at `pose`, clipped to [min, max]. Its critical angle is
/// spec.critical_angle_deg, or echo.critical_angle_deg when that is 0.
[[nodiscard]] double echo_sonar_range(const World& world, const Pose& pose, double body_radius_m, const SonarSpec& spec,
                                      const EchoOptions& echo) noexcept;
/// Bumper bits for a body of `radius_m` at `pose` (segments within `margin_m`
/// of an obstacle), `count` equal segments, bit 0 centred ahead, CCW.
[[nodiscard]] std::uint8_t bumper_bits(const World& world, const Pose& pose, double radius_m, double margin_m,
                                       std::uint8_t count) noexcept;
/// Checks a body and options the way Simulation::create does.
common::Result<void> validate(const BodySpec& body, const SimOptions& options);

}  // namespace sim
