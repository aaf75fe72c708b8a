#include "obms/control/operator_gate.hpp"

#include <spdlog/spdlog.h>

namespace obms {

void OperatorGate::require_neutral(std::uint64_t current_seq) noexcept {
  need_neutral_ = true;
  stop_seq_ = current_seq;
}

void OperatorGate::operator_lost(std::uint64_t current_seq) noexcept {
  require_neutral(current_seq);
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
        require_neutral(in.seq);
        d.deadman_stop = true;
        spdlog::warn("deadman: no drive command for {:.3f} s, wheels zeroed", deadman_s_);
      }
    }
    d.deadman = policy == DrivePolicy::operator_drives;
    return d;
  }
  if (in.seq > stop_seq_ || !need_neutral_) {
    // A neutral command newer than the stop counts even if a later one has
    // already replaced it in the mailbox (the operator moved on quickly).
    if (need_neutral_ && in.neutral_seq > stop_seq_ && in.neutral_seen) need_neutral_ = false;
    if (!need_neutral_) {
      d.command = in.command;
      had_fresh_command_ = true;
      last_applied_seq_ = in.seq;
    }
  }
  return d;
}

}  // namespace obms
