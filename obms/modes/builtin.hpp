#pragma once
// The built-in modes: idle, teleop, autonomous.

#include "obms/modes/mode.hpp"

namespace obms {

/// Wheels at zero; the start mode and the fallback after any stop.
class IdleMode final : public Mode {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "idle"; }
  common::Result<void> enter(Learner&) override { return {}; }
  void step(TickContext&, StepResult& out) noexcept override { out.target = {}; }
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::none; }
  [[nodiscard]] bool moves() const noexcept override { return false; }
};

/// The operator drives; with learning on the network learns the operator's
/// command from the sensors (target = operator wheel command, normalised).
class TeleopMode final : public Mode {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "teleop"; }
  common::Result<void> enter(Learner&) override { return {}; }
  void step(TickContext& ctx, StepResult& out) noexcept override;
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::operator_drives; }
  [[nodiscard]] bool moves() const noexcept override { return true; }
};

/// The network drives. A fresh operator command is an intervention: it is
/// applied instead, and learned when learning is on (the paper's figure-8).
class AutonomousMode final : public Mode {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "autonomous"; }
  common::Result<void> enter(Learner& learner) override;
  void step(TickContext& ctx, StepResult& out) noexcept override;
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::operator_overrides; }
  [[nodiscard]] bool moves() const noexcept override { return true; }
};

}  // namespace obms
