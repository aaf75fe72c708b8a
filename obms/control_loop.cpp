#include "obms/control_loop.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <optional>

namespace obms {

ControlLoop::ControlLoop(Supervisor& supervisor, Blackboard& board, const Config& config, common::SimClock* sim_clock,
                         std::function<void()> heartbeat)
    : supervisor_(supervisor),
      board_(board),
      config_(config),
      sim_clock_(sim_clock),
      heartbeat_(std::move(heartbeat)),
      period_s_(supervisor.period_s()) {}

ControlLoop::~ControlLoop() { stop(); }

void ControlLoop::start() {
  const auto& c = config_.control;
  if (sim_clock_ != nullptr && (c.realtime_priority > 0 || c.lock_memory || !c.cpu_affinity.empty())) {
    // A lock-step clock free-running "fast" ticks back to back: at SCHED_FIFO
    // it would keep a core from every other thread of the machine.
    spdlog::info("[control] realtime_priority, lock_memory and cpu_affinity apply to the real clock only: "
                 "ignored with the lock-step clock");
  }
  thread_ = std::thread([this] { sim_clock_ != nullptr ? run_lockstep() : run_real(); });
}

void ControlLoop::stop() {
  if (stopped_) return;
  stopped_ = true;
  board_.request_stop();
  if (thread_.joinable()) thread_.join();
  supervisor_.stop();
}

LoopStatus ControlLoop::status() const {
  LoopStatus s;
  s.period_s = period_s_;
  s.overruns = overruns_.load();
  s.worst_late_s = worst_late_s_.load();
  std::lock_guard lock(realtime_mutex_);
  s.realtime = realtime_;
  return s;
}

void ControlLoop::beat() {
  if (heartbeat_) heartbeat_();
}

void ControlLoop::setup_realtime() {
  const auto& c = config_.control;
  if (c.realtime_priority == 0 && !c.lock_memory && c.cpu_affinity.empty()) return;
  RealtimeState state = apply_realtime(c, RealtimeCalls::system());
  for (const auto& w : state.warnings) spdlog::warn("{}", w);
  std::string cpus;
  for (const int cpu : state.cpus) cpus += (cpus.empty() ? "" : ",") + std::to_string(cpu);
  spdlog::info("control thread: {}, memory {}, CPUs {}",
               state.priority > 0 ? "SCHED_FIFO priority " + std::to_string(state.priority) : std::string("normal priority"),
               state.memory_locked ? "locked" : "not locked", cpus.empty() ? std::string("any") : cpus);
  state.warnings.clear();
  std::lock_guard lock(realtime_mutex_);
  realtime_ = std::move(state);
}

void ControlLoop::run_real() {
  using std::chrono::steady_clock;
  setup_realtime();
  // With the real clock a drive is written when it arrives (PROTOCOL.md
  // section 6), so an accepted drive wakes this thread.
  board_.set_wake_on_drive(true);
  const auto period = std::chrono::duration_cast<steady_clock::duration>(std::chrono::duration<double>(period_s_));
  const auto ms = [](steady_clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); };
  TickSchedule schedule(period, steady_clock::now());
  // Overruns are logged at once the first time, then at most once per
  // kOverrunReport, so that a machine that is overloaded for minutes does
  // not also fill the journal (status.loop.overruns has the exact count).
  constexpr auto kOverrunReport = std::chrono::seconds(10);
  std::uint64_t overruns_reported = 0;
  steady_clock::time_point last_report{};
  while (!board_.stop_requested()) {
    const auto now = steady_clock::now();
    const TickSchedule::Start start = schedule.start_tick(now);
    overruns_.store(schedule.overruns());
    worst_late_s_.store(std::chrono::duration<double>(schedule.worst_late()).count());
    if (start.overrun && (overruns_reported == 0 || now - last_report >= kOverrunReport)) {
      spdlog::warn("control loop overrun: tick {} started {:.1f} ms after its deadline (period {:.1f} ms); {} overrun(s) "
                   "since the last report, {} in all (status.loop.overruns)",
                   schedule.ticks(), ms(start.late), ms(period), schedule.overruns() - overruns_reported,
                   schedule.overruns());
      overruns_reported = schedule.overruns();
      last_report = now;
    }
    supervisor_.process_requests();
    supervisor_.tick();
    beat();
    // Between ticks, requests are executed as they come, and a new drive is
    // written to the wheels when it arrives (a lost operator's zero is
    // written by process_requests); the wait ends at the next tick's
    // absolute deadline (TickSchedule), which none of this moves.
    const auto deadline = schedule.deadline();
    std::optional<steady_clock::time_point> arrival_due;  // a drive waits out the write-rate bound
    while (steady_clock::now() < deadline && !board_.stop_requested()) {
      board_.wait_for_input_until(arrival_due ? std::min(*arrival_due, deadline) : deadline);
      supervisor_.process_requests();
      const bool arrived = board_.take_drive_arrival();
      if (!arrived && !(arrival_due && steady_clock::now() >= *arrival_due)) continue;
      arrival_due.reset();
      if (const auto wait = supervisor_.write_on_arrival()) arrival_due = steady_clock::now() + *wait;
    }
  }
  spdlog::info("control loop stopped: {} ticks, {} overrun(s), worst lateness {:.2f} ms", schedule.ticks(),
               schedule.overruns(), ms(schedule.worst_late()));
}

void ControlLoop::run_lockstep() {
  using std::chrono::steady_clock;
  const auto period = common::from_seconds(supervisor_.period_s());
  const auto real_period =
      std::chrono::duration_cast<steady_clock::duration>(std::chrono::duration<double>(supervisor_.period_s()));
  RealTimePacer pacer(real_period, steady_clock::now());
  bool paced = false;  // the real-time pacing released the coming tick
  auto last_beat = steady_clock::now();
  while (!board_.stop_requested()) {
    // Requests are executed only in the wait phase below, never between its
    // end and the tick: a `lockstep` enabled there would otherwise be
    // answered with tick k while tick k+1 then ran without the client's
    // step (issue 15). The first tick therefore runs before any request, so
    // a client enabling lock-step always gets a tick that has been done.
    supervisor_.tick();
    const auto done = supervisor_.ticks();
    pacer.after_tick(steady_clock::now(), paced);
    paced = false;
    if (steady_clock::now() - last_beat > std::chrono::milliseconds(50)) {
      beat();
      last_beat = steady_clock::now();
    }
    // Wait phase: requests are executed in arrival order while waiting, so
    // a lock-step client's messages before its step all apply before tick k+1.
    for (;;) {
      supervisor_.process_requests();
      if (board_.stop_requested()) return;
      const std::uint64_t client = supervisor_.lockstep_client();
      if (client != 0) {
        if (board_.acked_tick(client) >= done) break;
        board_.wait_for_input(std::chrono::milliseconds(100));
      } else if (config_.control.lockstep_free_run == FreeRun::fast) {
        break;
      } else if (config_.control.lockstep_free_run == FreeRun::pause) {
        board_.wait_for_input(std::chrono::milliseconds(100));
      } else {
        const auto now = steady_clock::now();
        if (now >= pacer.deadline()) {
          paced = true;
          break;
        }
        board_.wait_for_input(pacer.deadline() - now);
      }
      if (steady_clock::now() - last_beat > std::chrono::milliseconds(100)) {
        beat();
        last_beat = steady_clock::now();
      }
    }
    sim_clock_->advance(period);
  }
}

}  // namespace obms
