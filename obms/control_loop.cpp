#include "obms/control_loop.hpp"

#include <spdlog/spdlog.h>

#include <chrono>

namespace obms {

ControlLoop::ControlLoop(Supervisor& supervisor, Blackboard& board, const Config& config, common::SimClock* sim_clock,
                         std::function<void()> heartbeat)
    : supervisor_(supervisor), board_(board), config_(config), sim_clock_(sim_clock), heartbeat_(std::move(heartbeat)) {}

ControlLoop::~ControlLoop() { stop(); }

void ControlLoop::start() {
  thread_ = std::thread([this] { sim_clock_ != nullptr ? run_lockstep() : run_real(); });
}

void ControlLoop::stop() {
  if (stopped_) return;
  stopped_ = true;
  board_.request_stop();
  if (thread_.joinable()) thread_.join();
  supervisor_.stop();
}

void ControlLoop::beat() {
  if (heartbeat_) heartbeat_();
}

void ControlLoop::run_real() {
  using std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<steady_clock::duration>(std::chrono::duration<double>(supervisor_.period_s()));
  auto next = steady_clock::now();
  while (!board_.stop_requested()) {
    supervisor_.process_requests();
    supervisor_.tick();
    beat();
    next += period;
    auto now = steady_clock::now();
    if (now > next) {
      const double late = std::chrono::duration<double>(now - next).count();
      if (late > worst_overrun_s_.load()) worst_overrun_s_.store(late);
      // More than a whole period late: do not try to catch up with a burst.
      if (now > next + period) next = now;
    }
    // Between ticks, requests are executed as they come.
    while ((now = steady_clock::now()) < next && !board_.stop_requested()) {
      board_.wait_for_input(next - now);
      supervisor_.process_requests();
    }
  }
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
