#pragma once
// The control thread: runs Supervisor::tick() at the configured rate from a
// Clock. With a SimClock (lock-step) each tick advances the clock by one
// period; when a client lock-steps the loop, tick k+1 runs only after that
// client acknowledged tick k (PROTOCOL.md section 10); without one the clock
// free-runs as [control] lockstep_free_run says.

#include <atomic>
#include <functional>
#include <thread>

#include "common/clock.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/supervisor.hpp"

namespace obms {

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
