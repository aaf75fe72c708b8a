#pragma once
// The operator gate (DESIGN.md safety rules 2-4): which operator command is
// in force on a tick. It owns the three rules about the operator's commands,
// and nothing else sets their state:
//   - stale: a command older than deadman_s is not in force (deadman);
//   - neutral latch: after any stop, commands count again only once a
//     neutral one newer than the stop has arrived;
//   - the deadman stop itself, counted in deadman_trips().
// Control thread only.

#include <cstdint>
#include <optional>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "obms/blackboard.hpp"
#include "obms/modes/mode.hpp"

namespace obms {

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
  /// Latches the neutral rule: commands up to `current_seq` no longer count.
  void require_neutral(std::uint64_t current_seq) noexcept;
  /// The operator left: latch, and the next deadman is not a trip.
  void operator_lost(std::uint64_t current_seq) noexcept;
  /// A new lease: seq numbers start again.
  void new_lease() noexcept { stop_seq_ = 0; }

  [[nodiscard]] bool neutral_required() const noexcept { return need_neutral_; }
  [[nodiscard]] std::uint64_t deadman_trips() const noexcept { return deadman_trips_; }
  [[nodiscard]] std::optional<std::uint64_t> last_applied_seq() const noexcept { return last_applied_seq_; }

 private:
  double deadman_s_;
  bool need_neutral_ = true;
  std::uint64_t stop_seq_ = 0;  // seq in force at the last stop; clearing needs a newer one
  bool had_fresh_command_ = false;
  std::uint64_t deadman_trips_ = 0;
  std::optional<std::uint64_t> last_applied_seq_;
};

}  // namespace obms
