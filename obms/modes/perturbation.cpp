#include "obms/modes/perturbation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace obms {

TeachingPerturbation::TeachingPerturbation(const TeachingConfig& settings, double scale_rad_s,
                                           double neutral_rad_s) noexcept
    : scale_(scale_rad_s > 0.0 ? scale_rad_s : 0.0), neutral_(neutral_rad_s) {
  configure(settings);
}

void TeachingPerturbation::configure(const TeachingConfig& settings) noexcept {
  settings_ = settings;
  sigma_ = settings.perturb_turn * scale_;
  bound_ = settings.effective_max() * scale_;
  state_ = 0.0;
  rng_.seed(settings.perturb_seed);
  spare_.reset();
}

double TeachingPerturbation::gaussian(std::mt19937_64& rng, std::optional<double>& spare) noexcept {
  if (spare) {
    const double n = *spare;
    spare.reset();
    return n;
  }
  // (k + 0.5) / 2^53 with k the top 53 bits: strictly inside (0, 1).
  constexpr double kScale = 1.0 / 9007199254740992.0;
  const double u1 = (static_cast<double>(rng() >> 11) + 0.5) * kScale;
  const double u2 = (static_cast<double>(rng() >> 11) + 0.5) * kScale;
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double phi = 2.0 * std::numbers::pi * u2;
  spare = r * std::sin(phi);
  return r * std::cos(phi);
}

std::optional<hal::WheelCommand> TeachingPerturbation::step(const hal::WheelCommand& op, double period_s) noexcept {
  const bool neutral = std::fabs(op.left_rad_s) <= neutral_ && std::fabs(op.right_rad_s) <= neutral_;
  if (!enabled() || neutral || !(period_s > 0.0)) {
    state_ = 0.0;
    return std::nullopt;
  }
  const double a = std::exp(-period_s / settings_.perturb_tau_s);
  const double n = gaussian(rng_, spare_);
  state_ = std::clamp(a * state_ + std::sqrt(1.0 - a * a) * sigma_ * n, -bound_, bound_);
  return hal::WheelCommand{-state_, state_};
}

}  // namespace obms
