#pragma once
// The control loop takes its time from a Clock (DESIGN.md, "Threads of obms").
// With real hardware it is the steady clock. With the simulator it can be a
// SimClock that only moves when the loop advances it, so a whole experiment
// runs in lock-step, faster than real time and identical for the same seed.

#include <chrono>
#include <mutex>

namespace common {

/// Time since the clock's epoch (its construction) [ns].
using Duration = std::chrono::nanoseconds;

/// Converts a Duration to seconds [s].
constexpr double to_seconds(Duration d) noexcept {
  return std::chrono::duration<double>(d).count();
}
/// Converts seconds [s] to a Duration, rounded to the nearest nanosecond.
constexpr Duration from_seconds(double s) noexcept {
  return std::chrono::round<Duration>(std::chrono::duration<double>(s));
}

/// Source of time for the control loop. Thread-safe.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Time since the epoch [ns].
  [[nodiscard]] virtual Duration now() const noexcept = 0;
  /// Blocks until now() >= t (a real clock sleeps; a SimClock jumps to t).
  virtual void sleep_until(Duration t) noexcept = 0;
  /// True for a simulated clock (no real waiting ever happens).
  [[nodiscard]] virtual bool is_simulated() const noexcept = 0;
};

/// The steady clock, epoch at construction.
class SteadyClock final : public Clock {
 public:
  SteadyClock() noexcept;
  [[nodiscard]] Duration now() const noexcept override;
  void sleep_until(Duration t) noexcept override;
  [[nodiscard]] bool is_simulated() const noexcept override { return false; }

 private:
  std::chrono::steady_clock::time_point epoch_;
};

/// A clock that moves only when told to: sleep_until() and advance() jump
/// forward instantly. Time never goes backwards.
class SimClock final : public Clock {
 public:
  [[nodiscard]] Duration now() const noexcept override;
  void sleep_until(Duration t) noexcept override;
  [[nodiscard]] bool is_simulated() const noexcept override { return true; }
  /// Moves time forward by d (negative d is ignored).
  void advance(Duration d) noexcept;

 private:
  mutable std::mutex mutex_;
  Duration now_{0};
};

}  // namespace common
