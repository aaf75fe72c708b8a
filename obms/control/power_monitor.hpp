#pragma once
// The [power] rules (proto/PROTOCOL.md, "Battery"): what the battery's state
// means for the robot. The one owner of the battery level; the supervisor
// acts on it (refuses autonomous, leaves it for idle, caps teleop's speed).
// Pure and clock-free: the control thread passes the frame's battery and
// the control-clock time, so tests run it on made-up times. No allocation.
//
// Levels, from the charge fraction (with hysteresis, so a charge hovering on
// a threshold crosses it once, not every tick):
//   ok -> warning   below warning_fraction  (an event to every client, once)
//   -> critical     below critical_fraction (autonomous refused and left)
//   back up only above threshold + hysteresis_fraction (a charge, a swap).
//   fault           the sensor is there but its data is missing or
//                   implausible (NaN, a voltage or charge out of range, no
//                   battery on a robot configured to have one): treated as
//                   critical (the charge is unknown) and shown as a fault.
//   absent          no battery sensor on this robot (and none required).

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "obms/control/power_config.hpp"

namespace obms {

enum class PowerLevel : std::uint8_t { absent, ok, warning, critical, fault };
/// Wire name ("absent", "ok", "warning", "critical", "fault").
[[nodiscard]] const char* to_string(PowerLevel level) noexcept;

/// What the monitor knows, for the Snapshot (flat, no allocation).
struct PowerStatus {
  PowerLevel level = PowerLevel::absent;
  PowerLevel previous = PowerLevel::absent;  ///< the level before the last change
  hal::BatteryState battery;             ///< as last read
  /// [A] mean current over the window (from the drain of charge: see below).
  std::optional<double> average_current_a;
  /// [1/s] charge fraction drained per second over the window.
  std::optional<double> drain_per_s;
  /// [s] time until the critical level at the window's drain; none until the
  /// window has 10 s of data or while the charge does not fall.
  std::optional<double> remaining_s;
  std::uint64_t level_changes = 0;       ///< counts level changes (io sends a battery event on each)
  std::array<char, 96> reason{};         ///< why the level is what it is (fault text), NUL-terminated
  [[nodiscard]] std::string_view reason_view() const noexcept { return std::string_view(reason.data()); }
  /// True when autonomous motion is not allowed (critical or fault, rules on).
  bool restricts = false;
};

class PowerMonitor {
 public:
  explicit PowerMonitor(const PowerConfig& config) noexcept : config_(config) {}
  /// One control tick's battery reading at control-clock time `now`.
  /// Returns true when the level changed.
  bool update(const hal::BatteryState& battery, common::Duration now) noexcept;
  [[nodiscard]] const PowerStatus& status() const noexcept { return status_; }
  /// The teleop speed cap in force [rad/s], none when not restricted.
  [[nodiscard]] std::optional<double> speed_cap_rad_s() const noexcept;

 private:
  void set_reason(std::string_view text) noexcept;
  [[nodiscard]] PowerLevel level_for(double charge) const noexcept;

  PowerConfig config_;
  PowerStatus status_;
  // One (time, charge, current) sample per second, a ring over the window.
  struct Point {
    common::Duration t{0};
    double charge = 0.0;
    double current_a = 0.0;
  };
  static constexpr std::size_t kRing = 601;  // kMaxWindowS at 1 Hz, plus one
  std::array<Point, kRing> ring_{};
  std::size_t ring_next_ = 0;
  std::size_t ring_size_ = 0;
  std::optional<common::Duration> last_point_t_;
};

}  // namespace obms
