#pragma once
// The control thread: runs Supervisor::tick() at the configured rate from a
// Clock. With a SimClock (lock-step) each tick advances the clock by one
// period; when a client lock-steps the loop, tick k+1 runs only after that
// client acknowledged tick k (PROTOCOL.md section 10); without one the clock
// free-runs as [control] lockstep_free_run says.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>

#include "common/clock.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/supervisor.hpp"
#include "obms/realtime.hpp"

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

/// The real clock's tick deadlines (ControlLoop::run_real; issue 15). Tick
/// k is due at first_deadline + k x period on the steady clock, and the loop
/// sleeps until that absolute time: a late wake-up or a slow tick therefore
/// shortens the following wait instead of shifting every later tick, as a
/// relative sleep of one period would.
///
/// Lateness: how long after its deadline a tick started (0 when on time).
/// Overrun: a tick that starts more than one whole period after its
/// deadline. By then the next tick's deadline has passed as well, so at
/// least one tick's worth of control was lost. An overrun is counted, and
/// the schedule starts again from that tick (the next one is due a period
/// after it) rather than running the lost ticks in a burst, which would
/// command the wheels several times within a millisecond.
class TickSchedule {
 public:
  using Clock = std::chrono::steady_clock;

  /// `period`: one control period of wall time; the first tick is due at `first_deadline`.
  TickSchedule(Clock::duration period, Clock::time_point first_deadline) noexcept
      : period_(period), deadline_(first_deadline) {}

  /// What start_tick found.
  struct Start {
    Clock::duration late{0};  ///< how long after its deadline the tick started (>= 0)
    bool overrun = false;     ///< late by more than one period
  };

  /// A tick starts at `now`: measures it against its deadline, counts an
  /// overrun, and moves the deadline on to the next tick's.
  Start start_tick(Clock::time_point now) noexcept {
    Start s;
    if (now > deadline_) s.late = now - deadline_;
    s.overrun = s.late > period_;
    if (s.late > worst_late_) worst_late_ = s.late;
    if (s.overrun) ++overruns_;
    deadline_ = s.overrun ? now + period_ : deadline_ + period_;
    ++ticks_;
    return s;
  }
  /// When the coming tick is due.
  [[nodiscard]] Clock::time_point deadline() const noexcept { return deadline_; }
  [[nodiscard]] std::uint64_t ticks() const noexcept { return ticks_; }
  [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_; }
  /// The largest lateness of any tick so far.
  [[nodiscard]] Clock::duration worst_late() const noexcept { return worst_late_; }

 private:
  Clock::duration period_;
  Clock::time_point deadline_;
  std::uint64_t ticks_ = 0;
  std::uint64_t overruns_ = 0;
  Clock::duration worst_late_{0};
};

/// The loop's timekeeping as `status.loop` shows it (PROTOCOL.md section 7).
struct LoopStatus {
  double period_s = 0.0;          ///< [s] one control period
  std::uint64_t overruns = 0;     ///< TickSchedule overruns (real clock; 0 with the lock-step clock)
  double worst_late_s = 0.0;      ///< [s] largest tick lateness (real clock)
  RealtimeState realtime;         ///< the real-time setup in force (without warnings)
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
  /// Thread-safe: overruns, lateness and the real-time setup in force.
  [[nodiscard]] LoopStatus status() const;

 private:
  void run_real();
  void run_lockstep();
  /// [control] real-time setup of the calling (control) thread; warnings logged.
  void setup_realtime();
  void beat();

  Supervisor& supervisor_;
  Blackboard& board_;
  const Config& config_;
  common::SimClock* sim_clock_;
  std::function<void()> heartbeat_;
  std::thread thread_;
  double period_s_;
  // Written by the control thread, read by status() (the io thread).
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<double> worst_late_s_{0.0};
  mutable std::mutex realtime_mutex_;
  RealtimeState realtime_;  // guarded by realtime_mutex_
  bool stopped_ = false;
};

}  // namespace obms
