#pragma once
// The control thread: runs Supervisor::tick() at the configured rate from a
// Clock. With a SimClock (lock-step) each tick advances the clock by one
// period; when a client lock-steps the loop, tick k+1 runs only after that
// client acknowledged tick k (PROTOCOL.md section 10); without one the clock
// free-runs as [control] lockstep_free_run says.

#include <atomic>
#include <chrono>
#include <functional>
#include <thread>

#include "common/clock.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/supervisor.hpp"

namespace obms {

/// When the lock-step clock's next free-running tick is due in wall time
/// ([control] lockstep_free_run = "realtime"). Ticks this pacing released
/// keep a steady cadence, one period apart. A tick released any other way (a
/// lock-step client's step, "fast", the end of "pause") re-anchors the
/// deadline one period after that tick: stepped ticks run at the client's
/// speed, not the wall clock's, so a deadline carried over from them would be
/// ahead of the wall clock (free run stalls after fast steps) or behind it
/// (a catch-up burst after slow ones) (issue 15).
class RealTimePacer {
 public:
  using Clock = std::chrono::steady_clock;

  /// `period`: one control period of wall time; the first tick is due at `start`.
  RealTimePacer(Clock::duration period, Clock::time_point start) noexcept : period_(period), deadline_(start) {}

  /// A tick ran at `now`; `paced`: this pacing released it (its deadline had come).
  void after_tick(Clock::time_point now, bool paced) noexcept {
    deadline_ = paced ? deadline_ + period_ : now + period_;
    // A whole period late already (a slow tick, a loaded machine): start
    // again from now rather than catch up with a burst of ticks.
    if (deadline_ <= now) deadline_ = now + period_;
  }
  /// When the next free-running tick is due.
  [[nodiscard]] Clock::time_point deadline() const noexcept { return deadline_; }

 private:
  Clock::duration period_;
  Clock::time_point deadline_;
};

class ControlLoop {
 public:
  /// `sim_clock` is non-null for the lock-step clock (it is also the
  /// supervisor's clock). `heartbeat` is called from the loop at least every
  /// 100 ms of real time while it is healthy (systemd watchdog).
  ControlLoop(Supervisor& supervisor, Blackboard& board, const Config& config, common::SimClock* sim_clock,
              std::function<void()> heartbeat);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Starts the thread.
  void start();
  /// Asks the thread to stop, joins it, then zeroes the wheels and
  /// deactivates the robot (Supervisor::stop). Idempotent.
  void stop();
  /// Worst tick overrun seen [s] (real clock).
  [[nodiscard]] double worst_overrun_s() const noexcept { return worst_overrun_s_.load(); }

 private:
  void run_real();
  void run_lockstep();
  void beat();

  Supervisor& supervisor_;
  Blackboard& board_;
  const Config& config_;
  common::SimClock* sim_clock_;
  std::function<void()> heartbeat_;
  std::thread thread_;
  std::atomic<double> worst_overrun_s_{0.0};
  bool stopped_ = false;
};

}  // namespace obms
