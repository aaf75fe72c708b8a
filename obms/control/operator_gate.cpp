#include "obms/control/operator_gate.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace obms {

bool neutral_latch_admits(const NeutralLatch& latch, const OperatorInput& in) noexcept {
  if (!latch.latched) return true;
  // seq numbers are per lease: another lease's say nothing about this stop.
  const bool this_lease = in.lease_epoch == latch.lease_epoch;
  return this_lease && in.seq >= latch.first_counting_seq && in.neutral_seen &&
         in.neutral_seq >= latch.first_counting_seq;
}

void OperatorGate::require_neutral(const OperatorInput& latest) noexcept {
  need_neutral_ = true;
  // Between ticks the supervisor's copy of the input may predate a lease
  // change: the previous holder's seq numbers say nothing about the new
  // holder's commands (issue 15: a new operator's seq 1.. never counted).
  if (latest.lease_epoch != lease_epoch_ || !latest.has_command) return;
  first_counting_seq_ = std::max(first_counting_seq_, latest.seq + 1);
}

void OperatorGate::operator_lost(const OperatorInput& latest) noexcept {
  require_neutral(latest);
  had_fresh_command_ = false;
}

GateDecision OperatorGate::decide(common::Duration now, const OperatorInput& in, DrivePolicy policy,
                                  bool drives) noexcept {
  GateDecision d;
  drives = drives && policy != DrivePolicy::none;
  if (!drives || !in.has_command) {
    d.deadman = drives && policy == DrivePolicy::operator_drives;
    return d;
  }
  const bool fresh = common::to_seconds(now - in.received_t) <= deadman_s_ + 1e-9;
  if (!fresh) {
    if (had_fresh_command_) {
      had_fresh_command_ = false;
      // An override simply ends (the mode drives again); an operator who
      // drives and goes silent is a deadman stop.
      if (policy == DrivePolicy::operator_drives) {
        ++deadman_trips_;
        require_neutral(in);
        d.deadman_stop = true;
        spdlog::warn("deadman: no drive command for {:.3f} s, wheels zeroed", deadman_s_);
      }
    }
    d.deadman = policy == DrivePolicy::operator_drives;
    return d;
  }
  // Blackboard::post_drive() makes the same decision when it answers a drive.
  if (neutral_latch_admits(latch(), in)) {
    need_neutral_ = false;
    d.command = in.command;
    had_fresh_command_ = true;
    last_applied_seq_ = in.seq;
  }
  return d;
}

}  // namespace obms
