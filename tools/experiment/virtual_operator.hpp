#pragma once
// The virtual operator: a person with a joystick following the world's route
// as they see the robot (the ground-truth pose from telemetry). It steers by
// pure pursuit on the route, with a person's imperfections, all seeded and
// deterministic:
//   - reaction delay: it acts on the pose it saw `reaction_delay_s` ago;
//   - a cruise speed that wanders slowly (Ornstein-Uhlenbeck, relative sigma
//     `speed_variation`, time constant `speed_tau_s`) and slows in turns;
//   - a hand that is not steady: low-pass Gaussian noise on both stick axes.
// Its output is a stick deflection (rcss::StickState); the one conversion
// to wheel speeds is stick_to_wheels(), which calls rcss's TeleopMapping, the
// mapping every rcss joystick and keyboard session uses.
//
// Pure (no clocks, no I/O): update() is called once per control tick with
// the tick period it was constructed for; no allocation after reset().

#include <cstdint>
#include <numbers>
#include <random>
#include <span>
#include <vector>

#include "rcss/teleop_mapping.hpp"
#include "sim/world.hpp"
#include "tools/experiment/route_track.hpp"

namespace experiment {

/// [deg/rad]. One definition for the tool's sources (a unity build joins
/// them); every report since the tool began converts with it, so keep the
/// arithmetic (x / kDegPerRad, x * kDegPerRad) as it is: trials are chaotic
/// enough that a different rounding of a start heading changes results.
inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;

/// How the virtual operator drives.
struct OperatorOptions {
  double period_s = 0.05;           ///< [s] control tick (1 / control rate)
  double lookahead_m = 0.6;         ///< [m] pure-pursuit carrot distance along the route
  double cruise_m_s = 0.30;         ///< [m/s] preferred forward speed
  double speed_variation = 0.10;    ///< [1] relative sigma of the slowly wandering speed
  double speed_tau_s = 4.0;         ///< [s] time constant of the speed wander
  double turn_slowdown_s = 0.6;     ///< [s] speed /= 1 + this * |turn rate| (people slow in turns)
  double reaction_delay_s = 0.15;   ///< [s] acts on the pose seen this long ago
  double stick_noise = 0.03;        ///< [1] sigma of the hand's noise on each stick axis
  double stick_noise_tau_s = 0.3;   ///< [s] time constant of that noise
  double finish_slowdown_m = 0.0;   ///< [m] slows down linearly within this distance of the finish (0: drives through the goal at cruise speed, so the end of a demonstration does not teach stopping)
  double search_window_m = 1.5;     ///< [m] how far ahead along the route the operator looks for itself

  // --- A person's imperfections (issue 28; `experiment --operator human`
  // sets them, HumanStyle below). All off by default, so the project's own
  // operator drives exactly as before. Each is drawn once per run (a person
  // drives each demonstration a little differently) from the run's seed.
  /// [s] > reaction_delay_s: the run's delay is uniform in [reaction_delay_s, this]
  double reaction_delay_max_s = 0.0;
  /// [m/s] > cruise_m_s: the run's cruise speed is uniform in [cruise_m_s, this]
  double cruise_max_m_s = 0.0;
  /// [1] the run's steering gain is uniform in 1 +- this (a person turns more or less sharply)
  double steer_gain_variation = 0.0;
  /// [s] first-order lag of the stick behind the hand (0 = none)
  double stick_lag_s = 0.0;
  /// [stick units] the stick reports multiples of this (0 = continuous)
  double stick_quantum = 0.0;
  /// Stops (neutral stick, held) once the robot it sees enters the goal
  /// circle near the route's end, instead of steering to 0.02 m before the end.
  bool stop_in_goal = false;
};

/// The person-like operator's settings (`experiment --operator human`):
/// reacts to what it saw 0.2-0.3 s ago, a stick that lags 0.15 s and moves
/// in steps of 0.05, a speed of 0.24-0.40 m/s and a steering gain of
/// 0.8-1.2 drawn per run, and it stops when the robot enters the goal.
/// The hand's noise and the speed wander stay the project operator's.
[[nodiscard]] OperatorOptions human_style(OperatorOptions base) noexcept;

/// When the operator takes over from the autonomous robot (interventions).
struct StrayOptions {
  double max_route_distance_m = 0.35;  ///< [m] farther from the route than this: strayed
  double max_heading_error_deg = 60.0; ///< [deg] heading this far off the route's direction: wrong way
  double min_front_sonar_m = 0.20;     ///< [m] a front sonar (|angle| <= 30 deg) this close: about to collide
  double hand_back_distance_m = 0.12;  ///< [m] back on the route within this ...
  double hand_back_heading_deg = 15.0; ///< [deg] ... and aligned within this ...
  double hand_back_hold_s = 1.0;       ///< [s] ... for this long: hands back to the network
};

/// The stick-to-wheels conversion of every teleoperation in the experiment:
/// rcss's mapping (deadzone, expo, scaling, wheel limit).
[[nodiscard]] rcss::WheelCommand stick_to_wheels(const rcss::TeleopMapping& mapping,
                                                 const rcss::StickState& stick) noexcept;

class VirtualOperator {
 public:
  /// `track` must outlive the operator.
  VirtualOperator(const RouteTrack& track, const rcss::TeleopMapping& mapping, OperatorOptions options);

  /// Starts a new run from `start` (known exactly: the operator placed the
  /// robot there) with its own noise seed.
  void reset(const sim::Pose& start, std::uint64_t seed);
  /// One tick: sees `truth`, returns the stick deflection (deadman held).
  [[nodiscard]] rcss::StickState update(const sim::Pose& truth) noexcept;
  /// update() through the mapping: the wheel command to send.
  [[nodiscard]] rcss::WheelCommand command(const sim::Pose& truth) noexcept;

  /// [m] how far along the route the operator believes the robot is.
  [[nodiscard]] double route_s_m() const noexcept { return s_m_; }
  /// [m] the arc length that ends this run (see RouteTrack::finish_s).
  [[nodiscard]] double finish_s_m() const noexcept { return finish_s_m_; }
  /// The goal the operator stops in (with stop_in_goal; none: never stops there).
  void set_goal(const sim::Goal& goal) noexcept { goal_ = goal; }
  /// True once the operator has decided to stop in the goal (it holds the
  /// stick neutral from then on).
  [[nodiscard]] bool stopping() const noexcept { return stopping_; }
  /// This run's draws: [s] reaction delay, [m/s] cruise speed, steering gain.
  [[nodiscard]] double run_delay_s() const noexcept { return run_delay_s_; }
  [[nodiscard]] double run_cruise_m_s() const noexcept { return run_cruise_m_s_; }
  [[nodiscard]] double run_steer_gain() const noexcept { return run_steer_gain_; }
  /// Tracks the robot's progress without steering (used while the network
  /// drives, so a later take-over resumes from the right place).
  void observe(const sim::Pose& truth) noexcept;

  /// Stick axes that command (linear [m/s], angular [rad/s]) through the
  /// mapping: the inverse of its shaping and scaling (clamped to [-1, 1]).
  [[nodiscard]] rcss::StickState stick_for(double linear_m_s, double angular_rad_s) const noexcept;

  [[nodiscard]] const OperatorOptions& options() const noexcept { return options_; }

 private:
  double inverse_shape(double y) const noexcept;
  // The hand through the stick: lag and quantisation (none for the project operator).
  rcss::StickState hand(rcss::StickState wanted) noexcept;
  void track(const sim::Pose& seen) noexcept;

  const RouteTrack* track_;
  const rcss::TeleopMapping* mapping_;
  OperatorOptions options_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::vector<sim::Pose> delay_line_;  // ring of the last poses seen
  std::size_t delay_head_ = 0;
  std::size_t delay_fill_ = 0;
  double s_m_ = 0.0;
  double finish_s_m_ = 0.0;
  double speed_wander_ = 0.0;      // relative, OU process
  double noise_linear_ = 0.0;      // stick units, OU process
  double noise_angular_ = 0.0;
  sim::Goal goal_{};               // radius 0: none
  bool stopping_ = false;
  std::size_t delay_ticks_ = 0;    // this run's reaction delay
  double run_delay_s_ = 0.0;
  double run_cruise_m_s_ = 0.0;
  double run_steer_gain_ = 1.0;
  double stick_linear_ = 0.0;      // the lagging stick
  double stick_angular_ = 0.0;
};

/// Decides when the operator takes over from, and hands back to, the network.
class StrayMonitor {
 public:
  StrayMonitor(const RouteTrack& track, StrayOptions options, double period_s);
  /// Starts a run at arc length `start_s_m`.
  void reset(double start_s_m) noexcept;
  /// Feeds one tick (truth pose; sonar ranges with their mounting angles)
  /// and returns whether the operator is (now) in control.
  bool update(const sim::Pose& truth, std::span<const double> sonar_m, std::span<const double> sonar_angles_deg) noexcept;
  /// True while the operator is in control.
  [[nodiscard]] bool intervening() const noexcept { return intervening_; }
  /// Number of take-overs so far in this run.
  [[nodiscard]] int takeovers() const noexcept { return takeovers_; }
  /// Why the last take-over happened: "off_route", "wrong_way", "about_to_collide" or "".
  [[nodiscard]] const char* last_reason() const noexcept { return reason_; }

 private:
  const RouteTrack* track_;
  StrayOptions options_;
  double period_s_;
  double s_m_ = 0.0;
  bool intervening_ = false;
  int good_ticks_ = 0;  // consecutive ticks back on the route
  int hold_ticks_ = 1;  // hand_back_hold_s in ticks
  int takeovers_ = 0;
  const char* reason_ = "";
};

}  // namespace experiment
