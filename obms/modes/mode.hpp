#pragma once
// The Execution level's template (the paper's section 2.2): a mode is a
// class with enter / step / exit. Copy obms/modes/teleop_mode.cpp to start a
// new one, and see obms/modes/README.md for how to register it.
//
// The supervisor owns safety: it has already dropped stale commands, applied
// the deadman and the neutral rule before step(), and it applies the motion
// limits and stops to whatever step() returns. A mode only says what it
// would like the wheels to do.

#include <array>
#include <optional>
#include <string_view>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "obms/learner.hpp"

namespace obms {

class TeachingPerturbation;  // obms/modes/perturbation.hpp

/// What a mode sees on each tick.
struct TickContext {
  const hal::SensorFrame& frame;             ///< this tick's readings
  const hal::RobotDescription& robot;        ///< body and sensor facts
  double t_s;                                ///< [s] control-clock time
  double period_s;                           ///< [s] control period
  std::optional<hal::WheelCommand> operator_cmd;  ///< [rad/s] the operator's fresh command, if any
  bool learning;                             ///< the learning flag
  Learner& learner;                          ///< the network (control thread only)
  /// DART-style teaching perturbation ([teaching], set_learning); null when
  /// none is configured. Only teleop uses it (TeleopMode::step).
  TeachingPerturbation* teaching = nullptr;
};

/// What a mode answers.
struct StepResult {
  hal::WheelCommand target{};                      ///< [rad/s] wanted wheel speeds (limits come after)
  std::optional<std::array<double, 2>> learner_out;  ///< [rad/s] network output if evaluated
  bool learned = false;                            ///< the network was trained this tick
  bool unit_added = false;                         ///< ... and grew a unit
  bool intervention = false;                       ///< an operator command overrode the mode's own decision
  /// [rad/s] teaching perturbation added to `target` this tick (before the
  /// limits), if any; the supervisor returns the perturbation to rest otherwise.
  std::optional<hal::WheelCommand> perturbation;
};

class Mode {
 public:
  virtual ~Mode() = default;
  /// Name used on the wire (set_mode.mode) and in logs.
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  /// Called when the mode becomes active; an error refuses the transition
  /// (its code goes to the client, e.g. "no_model").
  virtual common::Result<void> enter(Learner& learner) = 0;
  /// One control tick. Must not block, allocate or throw.
  virtual void step(TickContext& ctx, StepResult& out) noexcept = 0;
  /// Called when another mode takes over (the wheels are zeroed after).
  virtual void exit() noexcept {}
  /// True when the mode accepts drive commands (teleop, autonomous).
  [[nodiscard]] virtual bool accepts_drive() const noexcept = 0;
  /// True when the mode may move the robot (operator loss stops it).
  [[nodiscard]] virtual bool moves() const noexcept = 0;
};

}  // namespace obms
