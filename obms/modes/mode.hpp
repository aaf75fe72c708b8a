#pragma once
// The Execution level's template (the paper's section 2.2): a mode is a
// class with enter / step / exit. Copy obms/modes/teleop_mode.cpp to start a
// new one, and see obms/modes/README.md for how to register it.
//
// The supervisor owns safety: it has already dropped stale commands, applied
// the deadman and the neutral rule before step(), and it applies the motion
// limits and stops to whatever step() returns. A mode only says what it
// would like the wheels to do, and declares (drive_policy, moves,
// needs_operator) how the supervisor's rules apply to it: the supervisor
// never compares mode names.

#include <array>
#include <optional>
#include <string_view>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "obms/blackboard.hpp"
#include "obms/control/safety_state.hpp"  // DrivePolicy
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
  common::Duration now{0};                   ///< [ns] control-clock time (replay paces by it)
  /// [rad/s] the learning target: operator_cmd through the supervisor's
  /// speed clip and slew limit, without a teaching perturbation
  /// (MotionLimiter::follow), present whenever operator_cmd is. A mode that
  /// learns from the operator learns this, not operator_cmd: the network is
  /// taught what the wheels could do, never a speed beyond the limit.
  std::optional<hal::WheelCommand> taught_cmd;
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
  /// The mode has finished its job (a replay played out): the supervisor
  /// returns to idle with `finished_reason`.
  bool finished = false;
  ModeReason finished_reason = ModeReason::request;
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
  /// Called when another mode (or a stop) takes over, with the reason; the
  /// wheels are zeroed after.
  virtual void exit(ModeReason /*why*/) noexcept {}
  /// How drive commands apply in this mode.
  [[nodiscard]] virtual DrivePolicy drive_policy() const noexcept = 0;
  /// True when the mode may move the robot: the store's fault and the
  /// operator's loss stop it, and the wheels are held at zero otherwise.
  [[nodiscard]] virtual bool moves() const noexcept = 0;
  /// True when the mode runs on the operator's behalf, so losing the
  /// operator ends it (every moving mode; replay too).
  [[nodiscard]] virtual bool needs_operator() const noexcept { return moves(); }
  /// True when set_mode may enter it by name (replay is entered by its own
  /// request, which opens the session first).
  [[nodiscard]] virtual bool selectable() const noexcept { return true; }
  /// Last word on the published snapshot of a tick in this mode (replay
  /// shows the recorded sample instead of the live one). Must not allocate.
  virtual void annotate(Snapshot& /*snapshot*/) const noexcept {}
};

}  // namespace obms
