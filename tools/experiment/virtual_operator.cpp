#include "tools/experiment/virtual_operator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace experiment {
namespace {


// One step of an Ornstein-Uhlenbeck process with stationary sigma `sigma`.
double ou_step(double x, double sigma, double tau_s, double dt_s, double gaussian) noexcept {
  if (tau_s <= 0.0 || sigma <= 0.0) return 0.0;
  const double a = std::exp(-dt_s / tau_s);
  return a * x + sigma * std::sqrt(1.0 - a * a) * gaussian;
}

double quantise(double x, double q) noexcept { return q > 0.0 ? std::round(x / q) * q : x; }

}  // namespace

OperatorOptions human_style(OperatorOptions base) noexcept {
  base.reaction_delay_s = 0.20;
  base.reaction_delay_max_s = 0.30;
  base.cruise_m_s = 0.24;
  base.cruise_max_m_s = 0.40;
  base.steer_gain_variation = 0.20;
  base.stick_lag_s = 0.15;
  base.stick_quantum = 0.05;
  base.stop_in_goal = true;
  return base;
}

rcss::WheelCommand stick_to_wheels(const rcss::TeleopMapping& mapping, const rcss::StickState& stick) noexcept {
  return mapping.map(stick);
}

VirtualOperator::VirtualOperator(const RouteTrack& track, const rcss::TeleopMapping& mapping, OperatorOptions options)
    : track_(&track), mapping_(&mapping), options_(options) {
  const double period = options_.period_s > 0.0 ? options_.period_s : 0.05;
  const double longest = std::max(options_.reaction_delay_s, options_.reaction_delay_max_s);
  const auto delay_ticks = static_cast<std::size_t>(std::lround(std::max(0.0, longest) / period));
  delay_line_.resize(delay_ticks + 1);
  delay_ticks_ = static_cast<std::size_t>(std::lround(std::max(0.0, options_.reaction_delay_s) / period));
}

void VirtualOperator::reset(const sim::Pose& start, std::uint64_t seed) {
  rng_.seed(seed);
  normal_.reset();
  std::fill(delay_line_.begin(), delay_line_.end(), start);
  delay_head_ = 0;
  delay_fill_ = delay_line_.size();
  s_m_ = track_->start_s(start);
  finish_s_m_ = track_->finish_s(s_m_);
  // Start the wander somewhere on its stationary distribution.
  speed_wander_ = options_.speed_variation * normal_(rng_);
  noise_linear_ = 0.0;
  noise_angular_ = 0.0;
  stopping_ = false;
  stick_linear_ = 0.0;
  stick_angular_ = 0.0;
  // A person's draws for this run, after the project operator's first draw
  // (so that its runs, which make none of these, stay as they were).
  const double period = options_.period_s > 0.0 ? options_.period_s : 0.05;
  run_delay_s_ = std::max(0.0, options_.reaction_delay_s);
  run_cruise_m_s_ = options_.cruise_m_s;
  run_steer_gain_ = 1.0;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (options_.reaction_delay_max_s > options_.reaction_delay_s) {
    run_delay_s_ += unit(rng_) * (options_.reaction_delay_max_s - options_.reaction_delay_s);
  }
  if (options_.cruise_max_m_s > options_.cruise_m_s) {
    run_cruise_m_s_ += unit(rng_) * (options_.cruise_max_m_s - options_.cruise_m_s);
  }
  if (options_.steer_gain_variation > 0.0) run_steer_gain_ += options_.steer_gain_variation * (2.0 * unit(rng_) - 1.0);
  delay_ticks_ = std::min(static_cast<std::size_t>(std::lround(run_delay_s_ / period)), delay_line_.size() - 1);
}

void VirtualOperator::track(const sim::Pose& seen) noexcept {
  const Projection p = track_->project({seen.x_m, seen.y_m}, s_m_ - 0.2, s_m_ + options_.search_window_m);
  s_m_ = std::max(s_m_ - 0.2, p.s_m);
}

void VirtualOperator::observe(const sim::Pose& truth) noexcept {
  delay_line_[delay_head_] = truth;
  delay_head_ = (delay_head_ + 1) % delay_line_.size();
  track(truth);
}

double VirtualOperator::inverse_shape(double y) const noexcept {
  if (y == 0.0) return 0.0;
  const double target = std::min(std::abs(y), 1.0);
  // shape() is monotone on [0, 1]: bisect for the deflection giving `target`.
  double lo = 0.0;
  double hi = 1.0;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mapping_->shape(mid) < target) lo = mid;
    else hi = mid;
  }
  return std::copysign(hi, y);
}

rcss::StickState VirtualOperator::stick_for(double linear_m_s, double angular_rad_s) const noexcept {
  const auto& limits = mapping_->config().limits;
  rcss::StickState stick;
  stick.linear = inverse_shape(std::clamp(linear_m_s / limits.max_linear_m_s, -1.0, 1.0));
  stick.angular = inverse_shape(std::clamp(angular_rad_s / limits.max_angular_rad_s, -1.0, 1.0));
  stick.deadman = true;
  return stick;
}

rcss::StickState VirtualOperator::update(const sim::Pose& truth) noexcept {
  const double dt = options_.period_s;
  // The pose the operator reacts to: the one seen reaction_delay_s ago.
  delay_line_[delay_head_] = truth;
  // The entry delay_ticks_ ticks old (the oldest, when the run's delay is the longest).
  const std::size_t n = delay_line_.size();
  const sim::Pose seen = delay_line_[(delay_head_ + n - delay_ticks_) % n];
  delay_head_ = (delay_head_ + 1) % n;
  track(seen);

  speed_wander_ = ou_step(speed_wander_, options_.speed_variation, options_.speed_tau_s, dt, normal_(rng_));
  noise_linear_ = ou_step(noise_linear_, options_.stick_noise, options_.stick_noise_tau_s, dt, normal_(rng_));
  noise_angular_ = ou_step(noise_angular_, options_.stick_noise, options_.stick_noise_tau_s, dt, normal_(rng_));

  const double remaining_m = finish_s_m_ - s_m_;
  if (options_.stop_in_goal && goal_.radius_m > 0.0 && !stopping_ &&
      remaining_m <= goal_.radius_m + options_.lookahead_m &&
      std::hypot(seen.x_m - goal_.centre.x, seen.y_m - goal_.centre.y) <= goal_.radius_m) {
    stopping_ = true;  // the robot it sees is in the goal: let go of the stick
  }
  if (stopping_ || remaining_m <= 0.02) return hand(rcss::StickState{0.0, 0.0, true});

  const sim::Vec2 carrot = track_->point_at(std::min(s_m_ + options_.lookahead_m, finish_s_m_));
  const double dx = carrot.x - seen.x_m;
  const double dy = carrot.y - seen.y_m;
  const double dist = std::max(std::hypot(dx, dy), 1e-3);
  const double alpha = wrap_pi(std::atan2(dy, dx) - seen.heading_rad);

  double v = run_cruise_m_s_ * std::max(0.2, 1.0 + speed_wander_);
  double w = 0.0;
  if (std::abs(alpha) > std::numbers::pi / 3.0) {
    // Facing away from the route: creep and turn towards it.
    v = 0.05;
    w = std::copysign(1.0, alpha);
  } else {
    const double curvature = 2.0 * std::sin(alpha) / dist;  // [1/m] pure pursuit
    v /= 1.0 + options_.turn_slowdown_s * std::abs(v * curvature);
    if (options_.finish_slowdown_m > 0.0) v *= std::clamp(remaining_m / options_.finish_slowdown_m, 0.3, 1.0);
    w = v * curvature * run_steer_gain_;
  }
  rcss::StickState stick = stick_for(v, w);
  stick.linear = std::clamp(stick.linear + noise_linear_, -1.0, 1.0);
  stick.angular = std::clamp(stick.angular + noise_angular_, -1.0, 1.0);
  return hand(stick);
}

rcss::StickState VirtualOperator::hand(rcss::StickState wanted) noexcept {
  if (options_.stick_lag_s <= 0.0 && options_.stick_quantum <= 0.0) return wanted;  // the project operator
  // The stick follows the hand with a first-order lag and reports steps.
  const double a = options_.stick_lag_s > 0.0 ? 1.0 - std::exp(-options_.period_s / options_.stick_lag_s) : 1.0;
  stick_linear_ += a * (wanted.linear - stick_linear_);
  stick_angular_ += a * (wanted.angular - stick_angular_);
  rcss::StickState out = wanted;
  out.linear = std::clamp(quantise(stick_linear_, options_.stick_quantum), -1.0, 1.0);
  out.angular = std::clamp(quantise(stick_angular_, options_.stick_quantum), -1.0, 1.0);
  return out;
}

rcss::WheelCommand VirtualOperator::command(const sim::Pose& truth) noexcept {
  return stick_to_wheels(*mapping_, update(truth));
}

StrayMonitor::StrayMonitor(const RouteTrack& track, StrayOptions options, double period_s)
    : track_(&track),
      options_(options),
      period_s_(period_s),
      hold_ticks_(std::max(1, static_cast<int>(std::ceil(options.hand_back_hold_s / std::max(period_s, 1e-6) - 1e-9)))) {}

void StrayMonitor::reset(double start_s_m) noexcept {
  s_m_ = start_s_m;
  intervening_ = false;
  good_ticks_ = 0;
  takeovers_ = 0;
  reason_ = "";
}

bool StrayMonitor::update(const sim::Pose& truth, std::span<const double> sonar_m,
                          std::span<const double> sonar_angles_deg) noexcept {
  const Projection p = track_->project({truth.x_m, truth.y_m}, s_m_ - 0.2, s_m_ + 1.5);
  s_m_ = std::max(s_m_ - 0.2, p.s_m);
  const double heading_error_deg = std::abs(wrap_pi(truth.heading_rad - track_->heading_at(s_m_))) * kDegPerRad;
  double front_m = 1e9;
  for (std::size_t i = 0; i < sonar_m.size() && i < sonar_angles_deg.size(); ++i) {
    if (std::abs(sonar_angles_deg[i]) <= 30.0) front_m = std::min(front_m, sonar_m[i]);
  }
  if (!intervening_) {
    const char* why = "";
    if (p.distance_m > options_.max_route_distance_m) why = "off_route";
    else if (heading_error_deg > options_.max_heading_error_deg) why = "wrong_way";
    else if (front_m < options_.min_front_sonar_m) why = "about_to_collide";
    if (*why != '\0') {
      intervening_ = true;
      good_ticks_ = 0;
      ++takeovers_;
      reason_ = why;
    }
    return intervening_;
  }
  const bool good = p.distance_m <= options_.hand_back_distance_m && heading_error_deg <= options_.hand_back_heading_deg;
  good_ticks_ = good ? good_ticks_ + 1 : 0;
  if (good_ticks_ >= hold_ticks_) intervening_ = false;
  return intervening_;
}

}  // namespace experiment
