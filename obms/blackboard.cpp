#include "obms/blackboard.hpp"

#include "obms/control/operator_gate.hpp"  // the neutral rule

namespace obms {

const char* to_string(ModeReason r) noexcept {
  switch (r) {
    case ModeReason::start: return "start";
    case ModeReason::request: return "request";
    case ModeReason::bumper: return "bumper";
    case ModeReason::estop_request: return "estop_request";
    case ModeReason::board_estop: return "board_estop";
    case ModeReason::hal_fault: return "hal_fault";
    case ModeReason::reset: return "reset";
    case ModeReason::operator_lost: return "operator_lost";
    case ModeReason::replay: return "replay";
    case ModeReason::replay_end: return "replay_end";
    case ModeReason::store_fault: return "store_fault";
    case ModeReason::battery_critical: return "battery_critical";
  }
  return "unknown";
}

ModelSummary model_summary(const Snapshot& n) {
  ModelSummary m;
  m.units = n.units;
  m.inputs = n.network_inputs;
  m.observations = n.observations;
  m.samples_used = n.samples_used;
  m.kept_samples = n.kept_samples;
  m.mirror = n.mirror;
  m.input_kind = std::string(n.input_kind.view());
  m.name = std::string(n.model_name.view());
  return m;
}

void Blackboard::wake_io() noexcept {
  if (waker_) waker_();
}

void Blackboard::publish(const Snapshot& s) noexcept {
  {
    std::lock_guard lock(mutex_);
    snapshot_ = s;
  }
  wake_io();
}

void Blackboard::latest(Snapshot& out) const noexcept {
  std::lock_guard lock(mutex_);
  out = snapshot_;
}

std::optional<std::pair<common::Duration, hal::Pose2D>> Blackboard::latest_truth() const {
  std::lock_guard lock(mutex_);
  if (!snapshot_.frame.truth) return std::nullopt;
  return std::make_pair(snapshot_.t, *snapshot_.frame.truth);
}

void Blackboard::push_reply(LoopReply reply) {
  {
    std::lock_guard lock(mutex_);
    replies_.push_back(std::move(reply));
  }
  wake_io();
}

std::deque<LoopReply> Blackboard::take_replies() {
  std::lock_guard lock(mutex_);
  std::deque<LoopReply> out;
  out.swap(replies_);
  return out;
}

std::uint64_t Blackboard::set_lease(std::uint64_t holder) {
  std::uint64_t epoch = 0;
  {
    std::lock_guard lock(mutex_);
    ++input_.lease_epoch;
    input_.holder = holder;
    input_.has_command = false;
    input_.command = {};
    input_.seq = 0;
    input_.neutral_seen = false;
    input_.neutral_seq = 0;
    input_pending_ = true;
    epoch = input_.lease_epoch;
  }
  // After unlocking, as post_drive: the operator's loss is written to the wheels at once.
  control_cv_.notify_all();
  return epoch;
}

std::pair<std::uint64_t, std::uint64_t> Blackboard::lease() const {
  std::lock_guard lock(mutex_);
  return {input_.lease_epoch, input_.holder};
}

DriveVerdict Blackboard::post_drive(std::uint64_t client_id, std::uint64_t seq, const hal::WheelCommand& cmd,
                                    common::Duration t, bool neutral) {
  bool wake = false;
  const DriveVerdict verdict = [&] {
    std::lock_guard lock(mutex_);
    if (client_id == 0 || client_id != input_.holder) return DriveVerdict::not_holder;
    if (input_.has_command && seq <= input_.seq) return DriveVerdict::stale;
    if (!neutral) {
      // An acknowledged command that is never applied would lie to the
      // operator (issue 15), so the operator gate's rule is applied here too,
      // to its latch as last published. A lease the control thread has not
      // seen yet will be latched when it does (every lease starts latched:
      // the operator changed), and all of its seq numbers follow that stop.
      const NeutralLatch latch = snapshot_.neutral_lease_epoch == input_.lease_epoch
                                     ? NeutralLatch{snapshot_.neutral_required, snapshot_.neutral_lease_epoch,
                                                    snapshot_.neutral_first_seq}
                                     : NeutralLatch::fresh(input_.lease_epoch);
      if (!neutral_latch_admits(latch, input_)) return DriveVerdict::neutral_required;
    }
    input_.has_command = true;
    input_.command = cmd;
    input_.seq = seq;
    input_.received_t = t;
    if (neutral) {
      input_.neutral_seen = true;
      input_.neutral_seq = seq;
    }
    // One wake-up per pending change: a flood of drives between two looks of
    // the control thread costs it one wake-up, and it writes the latest.
    if (wake_on_drive_ && !drive_arrived_) {
      drive_arrived_ = true;
      wake = true;
    }
    return DriveVerdict::accepted;
  }();
  // Woken after the mutex is free: a real-time control thread woken while
  // this (normal-priority) thread still held it would wait for it, and a
  // loaded machine may preempt this thread right there.
  if (wake) control_cv_.notify_all();
  return verdict;
}

void Blackboard::operator_input(OperatorInput& out) const noexcept {
  std::lock_guard lock(mutex_);
  out = input_;
}

void Blackboard::set_wake_on_drive(bool on) noexcept {
  std::lock_guard lock(mutex_);
  wake_on_drive_ = on;
  if (!on) drive_arrived_ = false;
}

bool Blackboard::take_drive_arrival() noexcept {
  std::lock_guard lock(mutex_);
  const bool arrived = drive_arrived_;
  drive_arrived_ = false;
  return arrived;
}

void Blackboard::push_request(LoopRequest request) {
  std::lock_guard lock(mutex_);
  requests_.emplace_back(std::move(request));
  input_pending_ = true;
  control_cv_.notify_all();
}

std::deque<LoopRequest> Blackboard::take_requests() {
  std::lock_guard lock(mutex_);
  std::deque<LoopRequest> out;
  // Up to the first step acknowledgement, which then counts: the requests
  // sent before a step run before the tick it releases, those after it
  // after that tick (PROTOCOL.md section 10).
  while (!requests_.empty()) {
    if (auto* ack = std::get_if<StepAck>(&requests_.front())) {
      apply_ack(*ack);
      requests_.pop_front();
      break;
    }
    out.push_back(std::move(std::get<LoopRequest>(requests_.front())));
    requests_.pop_front();
  }
  if (!requests_.empty()) input_pending_ = true;  // the rest: after the tick
  return out;
}

void Blackboard::apply_ack(const StepAck& ack) {
  if (ack_client_ != ack.client_id) {
    ack_client_ = ack.client_id;
    acked_tick_ = 0;
  }
  if (ack.tick > acked_tick_) acked_tick_ = ack.tick;
}

void Blackboard::ack_tick(std::uint64_t client_id, std::uint64_t tick) {
  std::lock_guard lock(mutex_);
  // Queued with the requests, so that it counts only once those sent
  // before it have been taken, and before those sent after it.
  requests_.emplace_back(StepAck{client_id, tick});
  input_pending_ = true;
  control_cv_.notify_all();
}

std::uint64_t Blackboard::acked_tick(std::uint64_t client_id) const {
  std::lock_guard lock(mutex_);
  return ack_client_ == client_id ? acked_tick_ : 0;
}

void Blackboard::request_stop() {
  std::lock_guard lock(mutex_);
  stop_ = true;
  control_cv_.notify_all();
}

bool Blackboard::stop_requested() const {
  std::lock_guard lock(mutex_);
  return stop_;
}

void Blackboard::wake_control() noexcept {
  std::lock_guard lock(mutex_);
  input_pending_ = true;
  control_cv_.notify_all();
}

void Blackboard::wait_for_input(std::chrono::nanoseconds timeout) {
  std::unique_lock lock(mutex_);
  control_cv_.wait_for(lock, timeout, [&] { return input_pending_ || drive_arrived_ || stop_; });
  input_pending_ = false;
}

void Blackboard::wait_for_input_until(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock lock(mutex_);
  control_cv_.wait_until(lock, deadline, [&] { return input_pending_ || drive_arrived_ || stop_; });
  input_pending_ = false;
}

}  // namespace obms
