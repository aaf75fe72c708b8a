#pragma once
// The operator gate (DESIGN.md safety rules 2-4): which operator command is
// in force on a tick. It owns the three rules about the operator's commands,
// and nothing else sets their state:
//   - stale: a command older than deadman_s is not in force (deadman);
//   - neutral latch: after any stop, commands count again only once a
//     neutral one newer than the stop has arrived. "Newer" is within one
//     lease: seq numbers are per lease (PROTOCOL.md section 6), so a stop
//     remembers the lease it belongs to and a new lease starts afresh;
//   - the deadman stop itself, counted in deadman_trips().
// Control thread only.

#include <cstdint>
#include <optional>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "obms/blackboard.hpp"
#include "obms/modes/mode.hpp"

namespace obms {

/// The neutral latch's state, as the gate holds it and the Snapshot publishes
/// it (neutral_required, neutral_lease_epoch, neutral_first_seq).
struct NeutralLatch {
  bool latched = true;                  ///< a neutral command is required before commands count
  std::uint64_t lease_epoch = 0;        ///< the lease whose seq numbers first_counting_seq refers to
  std::uint64_t first_counting_seq = 0; ///< a neutral command with this seq or later (on that lease) clears it
  /// The latch a lease starts with: every lease starts latched (the operator
  /// changed), and all of its seq numbers follow that stop.
  [[nodiscard]] static NeutralLatch fresh(std::uint64_t epoch) noexcept { return {true, epoch, 0}; }
  friend bool operator==(const NeutralLatch&, const NeutralLatch&) = default;
};

/// The neutral rule (PROTOCOL.md section 6), the one copy the gate and
/// Blackboard::post_drive() both apply: whether the operator's commands in
/// `input` count under `latch`. They do when it is not latched, or when a
/// neutral command newer than the stop arrived on the latch's lease (even
/// if a later command has already replaced it in the mailbox: the operator
/// moved on quickly). Pure.
[[nodiscard]] bool neutral_latch_admits(const NeutralLatch& latch, const OperatorInput& input) noexcept;

/// What the gate decided for one tick.
struct GateDecision {
  std::optional<hal::WheelCommand> command;  ///< [rad/s] the operator's command in force
  bool deadman_stop = false;                 ///< the deadman tripped on this tick: zero the wheels at once
  bool deadman = false;                      ///< the deadman holds the wheels at zero (telemetry)
};

class OperatorGate {
 public:
  explicit OperatorGate(double deadman_s) : deadman_s_(deadman_s) {}

  /// The command in force at `now` in a mode with `policy`; `drives` is
  /// false when no mode may take commands now (stopped).
  GateDecision decide(common::Duration now, const OperatorInput& input, DrivePolicy policy, bool drives) noexcept;
  /// Latches the neutral rule: the commands in `latest` (the operator's side
  /// as last copied from the blackboard) no longer count. A copy from an
  /// earlier lease than the gate's names another holder's seq numbers and
  /// only latches.
  void require_neutral(const OperatorInput& latest) noexcept;
  /// The operator left: latch, and the next deadman is not a trip.
  void operator_lost(const OperatorInput& latest) noexcept;
  /// A new lease (OperatorInput::lease_epoch): its seq numbers start again,
  /// and every command on it is newer than any stop before it.
  void new_lease(std::uint64_t epoch) noexcept {
    lease_epoch_ = epoch;
    first_counting_seq_ = 0;
  }

  [[nodiscard]] bool neutral_required() const noexcept { return need_neutral_; }
  /// The latch as it stands (what the Snapshot publishes).
  [[nodiscard]] NeutralLatch latch() const noexcept { return {need_neutral_, lease_epoch_, first_counting_seq_}; }
  [[nodiscard]] std::uint64_t deadman_trips() const noexcept { return deadman_trips_; }
  [[nodiscard]] std::optional<std::uint64_t> last_applied_seq() const noexcept { return last_applied_seq_; }
  /// The lease the latch refers to (OperatorInput::lease_epoch).
  [[nodiscard]] std::uint64_t lease_epoch() const noexcept { return lease_epoch_; }
  /// While latched: the lowest seq of lease_epoch() that is newer than the
  /// stop (a neutral command from it on clears the latch).
  [[nodiscard]] std::uint64_t first_counting_seq() const noexcept { return first_counting_seq_; }

 private:
  double deadman_s_;
  bool need_neutral_ = true;
  std::uint64_t lease_epoch_ = 0;         // the lease whose seq numbers first_counting_seq_ compares with
  std::uint64_t first_counting_seq_ = 0;  // commands below it were received before the last stop
  bool had_fresh_command_ = false;
  std::uint64_t deadman_trips_ = 0;
  std::optional<std::uint64_t> last_applied_seq_;
};

}  // namespace obms
