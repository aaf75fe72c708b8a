#include "obms/control/operator_gate.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace obms {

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
  const bool this_lease = in.lease_epoch == lease_epoch_;
  if ((this_lease && in.seq >= first_counting_seq_) || !need_neutral_) {
    // A neutral command newer than the stop counts even if a later one has
    // already replaced it in the mailbox (the operator moved on quickly).
    // Blackboard::post_drive() makes the same decision when it answers a drive.
    if (need_neutral_ && this_lease && in.neutral_seen && in.neutral_seq >= first_counting_seq_) need_neutral_ = false;
    if (!need_neutral_) {
      d.command = in.command;
      had_fresh_command_ = true;
      last_applied_seq_ = in.seq;
    }
  }
  return d;
}

}  // namespace obms
