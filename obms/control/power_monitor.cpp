#include "obms/control/power_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace obms {

const char* to_string(PowerLevel level) noexcept {
  switch (level) {
    case PowerLevel::absent: return "absent";
    case PowerLevel::ok: return "ok";
    case PowerLevel::warning: return "warning";
    case PowerLevel::critical: return "critical";
    case PowerLevel::fault: return "fault";
  }
  return "fault";
}

void PowerMonitor::set_reason(std::string_view text) noexcept {
  const std::size_t n = std::min(text.size(), status_.reason.size() - 1);
  std::copy_n(text.data(), n, status_.reason.data());
  status_.reason[n] = '\0';
}

PowerLevel PowerMonitor::level_for(double charge) const noexcept {
  const PowerLevel prev = status_.level;
  PowerLevel next = PowerLevel::ok;
  if (charge < config_.critical_fraction) {
    next = PowerLevel::critical;
  } else if (charge < config_.warning_fraction) {
    next = PowerLevel::warning;
  }
  // Hysteresis: a level is left upwards only clearly above its threshold.
  const double h = config_.hysteresis_fraction;
  if (prev == PowerLevel::critical && next != PowerLevel::critical && charge < config_.critical_fraction + h) {
    next = PowerLevel::critical;
  }
  if ((prev == PowerLevel::warning || prev == PowerLevel::critical) && next == PowerLevel::ok &&
      charge < config_.warning_fraction + h) {
    next = PowerLevel::warning;
  }
  return next;
}

bool PowerMonitor::update(const hal::BatteryState& battery, common::Duration now) noexcept {
  status_.battery = battery;
  const PowerLevel before = status_.level;
  PowerLevel next = PowerLevel::absent;
  char text[96];
  text[0] = '\0';
  if (!battery.present) {
    if (config_.required) {
      next = PowerLevel::fault;
      std::snprintf(text, sizeof text, "no battery data: the backend reports no battery sensor ([power] required)");
    }
  } else if (!std::isfinite(battery.voltage_v) || !std::isfinite(battery.current_a) ||
             !std::isfinite(battery.charge_fraction)) {
    next = PowerLevel::fault;
    std::snprintf(text, sizeof text, "battery data missing (voltage %s, current %s, charge %s)",
                  std::isfinite(battery.voltage_v) ? "ok" : "none", std::isfinite(battery.current_a) ? "ok" : "none",
                  std::isfinite(battery.charge_fraction) ? "ok" : "none");
  } else if (battery.voltage_v < config_.min_voltage_v || battery.voltage_v > config_.max_voltage_v) {
    next = PowerLevel::fault;
    std::snprintf(text, sizeof text, "battery voltage %.2f V implausible (plausible %.1f..%.1f V)", battery.voltage_v,
                  config_.min_voltage_v, config_.max_voltage_v);
  } else if (std::abs(battery.current_a) > config_.max_abs_current_a) {
    next = PowerLevel::fault;
    std::snprintf(text, sizeof text, "battery current %.1f A implausible (plausible within +-%.0f A)", battery.current_a,
                  config_.max_abs_current_a);
  } else if (battery.charge_fraction < 0.0 || battery.charge_fraction > 1.0) {
    next = PowerLevel::fault;
    std::snprintf(text, sizeof text, "battery charge %.3f implausible (must be 0..1)", battery.charge_fraction);
  } else {
    next = level_for(battery.charge_fraction);
    if (next == PowerLevel::warning) {
      std::snprintf(text, sizeof text, "battery charge %.0f %% below the warning level %.0f %%",
                    battery.charge_fraction * 100.0, config_.warning_fraction * 100.0);
    } else if (next == PowerLevel::critical) {
      std::snprintf(text, sizeof text, "battery charge %.0f %% below the critical level %.0f %%",
                    battery.charge_fraction * 100.0, config_.critical_fraction * 100.0);
    }
  }
  status_.level = next;
  set_reason(text);
  status_.restricts = config_.enabled && (next == PowerLevel::critical || next == PowerLevel::fault);

  // The average over the window: one point a second (a fault's data is not
  // a point; a recovered sensor starts a new window).
  const bool good = next != PowerLevel::fault && next != PowerLevel::absent;
  if (!good) {
    ring_size_ = 0;
    last_point_t_.reset();
  } else if (!last_point_t_ || now - *last_point_t_ >= std::chrono::seconds(1)) {
    last_point_t_ = now;
    ring_[ring_next_] = Point{now, battery.charge_fraction, battery.current_a};
    ring_next_ = (ring_next_ + 1) % kRing;
    ring_size_ = std::min(ring_size_ + 1, kRing);
    // Drop points older than the window (the oldest is just behind the newest's run).
    const auto window = common::from_seconds(config_.average_window_s);
    while (ring_size_ > 1) {
      const std::size_t oldest = (ring_next_ + kRing - ring_size_) % kRing;
      if (now - ring_[oldest].t <= window) break;
      --ring_size_;
    }
  }
  status_.average_current_a.reset();
  status_.drain_per_s.reset();
  status_.remaining_s.reset();
  if (good && ring_size_ >= 2) {
    const std::size_t oldest = (ring_next_ + kRing - ring_size_) % kRing;
    const std::size_t newest = (ring_next_ + kRing - 1) % kRing;
    double sum = 0.0;
    for (std::size_t k = 0; k < ring_size_; ++k) sum += ring_[(oldest + k) % kRing].current_a;
    status_.average_current_a = sum / static_cast<double>(ring_size_);
    const double span_s = common::to_seconds(ring_[newest].t - ring_[oldest].t);
    if (span_s >= 10.0) {
      const double drain = (ring_[oldest].charge - ring_[newest].charge) / span_s;
      status_.drain_per_s = drain;
      const double above = battery.charge_fraction - config_.critical_fraction;
      if (above <= 0.0) {
        status_.remaining_s = 0.0;
      } else if (drain > 0.0) {
        status_.remaining_s = above / drain;
      }
    }
  }
  if (next != before) {
    status_.previous = before;
    ++status_.level_changes;
  }
  return next != before;
}

std::optional<double> PowerMonitor::speed_cap_rad_s() const noexcept {
  if (!status_.restricts) return std::nullopt;
  return config_.critical_max_wheel_speed_rad_s;
}

}  // namespace obms
