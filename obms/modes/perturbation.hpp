#pragma once
// DART-style noise injection while teaching (Laskey et al. 2017; issue 11):
// while the operator teaches in teleop with learning on, the robot executes
// the operator's command plus a small, slowly varying, bounded turn
// perturbation d (left - d, right + d), so it drifts off the nominal path and
// the operator's corrections get demonstrated too. The network always learns
// the operator's own command, never the perturbed one.
//
// d is an Ornstein-Uhlenbeck process advanced once per control tick with the
// exact discretisation  a = exp(-dt / tau),  d = a d + sqrt(1 - a^2) sigma n,
// n ~ N(0, 1), then clamped to [-bound, bound]. n comes from std::mt19937_64
// through this file's own uniform mapping and Box-Muller, so a seed gives the
// same sequence with any standard library. The state returns to 0 whenever
// the perturbation is not applied (operator stopped, neutral command,
// learning off, another mode), so each teaching stretch starts from zero.
//
// Pure arithmetic; step() never allocates or throws. Owned by the supervisor
// (control thread) and handed to modes in TickContext::teaching.

#include <cstdint>
#include <optional>
#include <random>

#include "hal/robot.hpp"
#include "obms/config.hpp"

namespace obms {

class TeachingPerturbation {
 public:
  /// `scale_rad_s`: the maximum wheel speed the fractions refer to ([safety]
  /// max_wheel_speed_rad_s capped by the robot's); `neutral_rad_s`: a
  /// command with both wheels within it is neutral and never perturbed.
  TeachingPerturbation(const TeachingConfig& settings, double scale_rad_s, double neutral_rad_s) noexcept;

  /// New settings (already checked, see check_teaching): the state returns
  /// to 0 and the RNG restarts from settings.perturb_seed.
  void configure(const TeachingConfig& settings) noexcept;

  /// One teaching tick with the operator's fresh command `op`: advances the
  /// process by `period_s` and returns the perturbation to add to `op`
  /// ({-d, +d} [rad/s]); nullopt (state back to 0, nothing drawn) when the
  /// perturbation is off or `op` is neutral.
  [[nodiscard]] std::optional<hal::WheelCommand> step(const hal::WheelCommand& op, double period_s) noexcept;
  /// A tick without perturbation: the state returns to 0.
  void rest() noexcept { state_ = 0.0; }

  /// perturb_turn > 0 and a bound > 0.
  [[nodiscard]] bool enabled() const noexcept { return sigma_ > 0.0 && bound_ > 0.0; }
  [[nodiscard]] const TeachingConfig& settings() const noexcept { return settings_; }
  /// [rad/s] sigma of d.
  [[nodiscard]] double sigma_rad_s() const noexcept { return sigma_; }
  /// [rad/s] bound on |d|.
  [[nodiscard]] double bound_rad_s() const noexcept { return bound_; }
  /// [rad/s] the maximum wheel speed the fractions refer to.
  [[nodiscard]] double scale_rad_s() const noexcept { return scale_; }
  /// [rad/s] the current d (0 at rest).
  [[nodiscard]] double state_rad_s() const noexcept { return state_; }

  /// A standard normal draw from `rng`: Box-Muller over 53-bit uniforms in
  /// (0, 1), both values of a pair used (`spare` holds the second).
  static double gaussian(std::mt19937_64& rng, std::optional<double>& spare) noexcept;

 private:
  TeachingConfig settings_;
  double scale_;
  double neutral_;
  double sigma_ = 0.0;
  double bound_ = 0.0;
  double state_ = 0.0;
  std::mt19937_64 rng_;
  std::optional<double> spare_;
};

}  // namespace obms
