#include "sim/battery.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace sim {

namespace {
// Typical resting voltage of a LiFePO4 cell against its state of charge at
// 25 degC (the shape every maker's 26650 data sheet shows: a steep knee
// below 10 %, a plateau near 3.3 V, a short rise above 90 %).
constexpr std::array<std::pair<double, double>, 15> kCellOcv{{
    {0.00, 2.50}, {0.02, 2.90}, {0.05, 3.05}, {0.10, 3.18}, {0.20, 3.24},
    {0.30, 3.27}, {0.40, 3.29}, {0.50, 3.30}, {0.60, 3.31}, {0.70, 3.32},
    {0.80, 3.33}, {0.90, 3.34}, {0.95, 3.36}, {0.99, 3.42}, {1.00, 3.45},
}};
constexpr double kSecondsPerHour = 3600.0;
}  // namespace

double lifepo4_cell_ocv_v(double charge_fraction) noexcept {
  const double s = std::isfinite(charge_fraction) ? std::clamp(charge_fraction, 0.0, 1.0) : 0.0;
  for (std::size_t i = 1; i < kCellOcv.size(); ++i) {
    const auto [s1, v1] = kCellOcv[i];
    if (s <= s1) {
      const auto [s0, v0] = kCellOcv[i - 1];
      return v0 + (v1 - v0) * (s - s0) / (s1 - s0);
    }
  }
  return kCellOcv.back().second;
}

double lifepo4_charge_from_ocv(double cell_v) noexcept {
  if (!std::isfinite(cell_v) || cell_v <= kCellOcv.front().second) return 0.0;
  for (std::size_t i = 1; i < kCellOcv.size(); ++i) {
    const auto [s1, v1] = kCellOcv[i];
    if (cell_v <= v1) {
      const auto [s0, v0] = kCellOcv[i - 1];
      return s0 + (s1 - s0) * (cell_v - v0) / (v1 - v0);
    }
  }
  return 1.0;
}

Battery::Battery(const BatteryOptions& options) noexcept : options_(options) {
  set_charge_fraction(options.initial_charge_fraction);
  reading_.temperature_c = options_.ambient_c;
  step(0.0, 0.0);
}

double Battery::open_circuit_v() const noexcept {
  return options_.cells_in_series * lifepo4_cell_ocv_v(reading_.charge_fraction);
}

void Battery::set_charge_fraction(double fraction) noexcept {
  const double f = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  charge_as_ = f * options_.capacity_ah * kSecondsPerHour;
  reading_.charge_fraction = f;
}

void Battery::step(double dt_s, double load_w) noexcept {
  const double p = std::isfinite(load_w) ? std::max(0.0, load_w) : 0.0;
  const double e = open_circuit_v();
  const double r = options_.internal_resistance_ohm;
  // P = (E - I R) I  =>  I = (E - sqrt(E^2 - 4 R P)) / 2R, the smaller root
  // (the pack's working point); beyond E^2/4R the pack cannot deliver P.
  double i = 0.0;
  if (p > 0.0 && e > 0.0) {
    if (r > 0.0) {
      const double disc = std::max(0.0, e * e - 4.0 * r * p);
      i = (e - std::sqrt(disc)) / (2.0 * r);
    } else {
      i = p / e;
    }
  }
  const double dt = std::isfinite(dt_s) ? std::max(0.0, dt_s) : 0.0;
  charge_as_ = std::max(0.0, charge_as_ - i * dt);
  const double capacity_as = options_.capacity_ah * kSecondsPerHour;
  reading_.charge_fraction = capacity_as > 0.0 ? charge_as_ / capacity_as : 0.0;
  reading_.current_a = i;
  reading_.voltage_v = std::max(0.0, e - i * r);
  reading_.power_w = reading_.voltage_v * i;
  reading_.drawn_ah += i * dt / kSecondsPerHour;
  // One thermal mass: heated by I^2 R, cooled towards ambient (explicit
  // Euler; the time constant C/k is about 20 minutes, far above a substep).
  if (options_.heat_capacity_j_per_k > 0.0 && dt > 0.0) {
    const double heat_w = i * i * r - options_.cooling_w_per_k * (reading_.temperature_c - options_.ambient_c);
    reading_.temperature_c += heat_w * dt / options_.heat_capacity_j_per_k;
  }
}

double motor_power_w(const BatteryOptions& options, double torque_nm, double speed_rad_s) noexcept {
  if (!std::isfinite(torque_nm) || !std::isfinite(speed_rad_s)) return 0.0;
  const double mechanical = std::max(0.0, torque_nm * speed_rad_s);
  const double eta = options.drive_efficiency > 0.0 ? options.drive_efficiency : 1.0;
  return mechanical / eta + options.copper_loss_w_per_nm2 * torque_nm * torque_nm;
}

}  // namespace sim
