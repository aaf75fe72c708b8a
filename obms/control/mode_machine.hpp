#pragma once
// The mode state machine (DESIGN.md, PROTOCOL.md section 6): which mode is
// active, the safety states (estop, fault) that override every mode, and the
// one place where a mode change is recorded (previous mode, reason, count,
// log line, the sd_notify callback). Control thread only.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "obms/blackboard.hpp"
#include "obms/control/safety_state.hpp"
#include "obms/modes/registry.hpp"

namespace obms {

class ModeMachine {
 public:
  /// Starts in the registry's idle mode (ModeRegistry::idle; the registry must have one).
  explicit ModeMachine(ModeRegistry& modes);

  /// The mode that steps (idle while stopped).
  [[nodiscard]] Mode& active() const noexcept { return *mode_; }
  [[nodiscard]] SafetyState safety() const noexcept { return safety_; }
  /// The active mode's declarations as they apply now (all off while stopped).
  [[nodiscard]] ModeFlags flags() const noexcept;
  /// The wire name of the state: estop, fault, or the active mode's name.
  [[nodiscard]] std::string_view name() const noexcept;
  /// Normal and in the idle mode.
  [[nodiscard]] bool idle() const noexcept { return safety_ == SafetyState::normal && mode_ == idle_; }
  /// Normal and in a mode that moves the robot.
  [[nodiscard]] bool moving() const noexcept { return safety_ == SafetyState::normal && mode_->moves(); }
  /// A moving mode that drives by itself (the operator only overrides it):
  /// the network must not be replaced under it (model_load, model_reset).
  [[nodiscard]] bool mode_drives() const noexcept {
    return moving() && mode_->drive_policy() != DrivePolicy::operator_drives;
  }
  [[nodiscard]] const ModeRegistry& registry() const noexcept { return modes_; }

  /// Makes `next` the active mode (after next.enter() succeeded, done by the
  /// caller); the old one exits with `reason`.
  void switch_to(Mode& next, ModeReason reason);
  /// Back to idle (the active mode exits with `reason`).
  void to_idle(ModeReason reason) { switch_to(*idle_, reason); }
  /// Enters estop or fault: the active mode exits, idle is what runs after reset.
  void stop(SafetyState state, ModeReason reason);
  /// Leaves estop/fault for idle (reset).
  void clear();

  /// The last change, for the snapshot and the mode event.
  [[nodiscard]] std::string_view previous() const noexcept { return previous_; }
  [[nodiscard]] ModeReason reason() const noexcept { return reason_; }
  [[nodiscard]] std::uint64_t changes() const noexcept { return changes_; }
  /// Called on every change with the new state's name.
  void on_change(std::function<void(std::string_view)> callback) { callback_ = std::move(callback); }

 private:
  void record(std::string_view before, ModeReason reason, bool warn);

  ModeRegistry& modes_;
  Mode* idle_;
  Mode* mode_;
  SafetyState safety_ = SafetyState::normal;
  std::string previous_;  // the idle mode at start
  ModeReason reason_ = ModeReason::start;
  std::uint64_t changes_ = 0;
  std::function<void(std::string_view)> callback_;
};

}  // namespace obms
