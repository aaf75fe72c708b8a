#pragma once
// [power] in obms.toml (obms/control/power_monitor.hpp applies it). Its own
// small header so that obms/config.hpp need not include the monitor.

namespace obms {

/// [power]
struct PowerConfig {
  bool enabled = true;                 ///< apply the rules (false: shown, never acted on)
  bool required = false;               ///< a robot without a battery sensor is a fault
  double warning_fraction = 0.25;      ///< [1] warning below this charge
  double critical_fraction = 0.10;     ///< [1] critical below this charge
  double hysteresis_fraction = 0.02;   ///< [1] a level is left upwards only this far above its threshold
  /// [rad/s] teleop's wheel speed cap while critical or faulty, so the
  /// operator can still drive the robot home, slowly.
  double critical_max_wheel_speed_rad_s = 2.0;
  double average_window_s = 60.0;      ///< [s] the remaining-time estimate uses the drain over this long
  double min_voltage_v = 1.0;          ///< [V] plausible range of the pack voltage
  double max_voltage_v = 100.0;        ///< [V]
  double max_abs_current_a = 200.0;    ///< [A] plausible current magnitude
  static constexpr double kMaxWindowS = 600.0;  ///< upper end of average_window_s
  friend bool operator==(const PowerConfig&, const PowerConfig&) = default;
};

}  // namespace obms
