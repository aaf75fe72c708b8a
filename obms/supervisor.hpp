#pragma once
// The Management and supervision level: the mode state machine, the
// operator's command path and every safety rule of DESIGN.md, run by the
// control thread. tick() is one control cycle (HAL read, safety checks,
// the active mode's step, limits, HAL write, publish, store); requests from
// clients are executed by process_requests() between ticks. Tests drive
// both directly with a FakeRobot and a SimClock.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "hal/sim_control.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/learner.hpp"
#include "obms/limits.hpp"
#include "obms/modes/perturbation.hpp"
#include "obms/modes/registry.hpp"
#include "store/sample.hpp"

namespace obms {

/// Safety states that override every mode.
enum class SafetyState : std::uint8_t { normal, estop, fault };

class Recording;

class Supervisor {
 public:
  /// Everything it drives; all references outlive the Supervisor. `sim` is
  /// null on real hardware, `sink` null without a database.
  Supervisor(hal::Robot& robot, hal::SimControl* sim, common::Clock& clock, Blackboard& board, const Config& config,
             ModeRegistry& modes, Learner& learner, store::SampleSink* sink);

  /// Configures and activates the robot, loads [model] load_at_start, and
  /// publishes the first snapshot (mode idle). Errors name the device/file.
  [[nodiscard]] common::Result<void> start();
  /// Executes every queued request (replies go to the blackboard).
  void process_requests();
  /// One control cycle at clock.now().
  void tick() noexcept;
  /// Wheels to zero, robot deactivated (shutdown).
  void stop() noexcept;

  /// Ticks completed.
  [[nodiscard]] std::uint64_t ticks() const noexcept { return snapshot_.tick; }
  /// Client lock-stepping the loop (0 = none).
  [[nodiscard]] std::uint64_t lockstep_client() const noexcept { return lockstep_client_; }
  /// Current mode name (estop/fault included).
  [[nodiscard]] std::string_view mode_name() const noexcept { return snapshot_.mode.view(); }
  /// The snapshot of the last tick.
  [[nodiscard]] const Snapshot& snapshot() const noexcept { return snapshot_; }
  /// Control period [s].
  [[nodiscard]] double period_s() const noexcept { return period_s_; }
  /// Called on every mode change with the new mode name (sd_notify STATUS=).
  void on_mode_change(std::function<void(std::string_view)> callback) { mode_callback_ = std::move(callback); }
  /// The teaching perturbation (settings in force, state).
  [[nodiscard]] const TeachingPerturbation& teaching() const noexcept { return teaching_; }
  /// Attaches the database glue (obms/recording.hpp); before start(). Null = no database.
  void set_recording(Recording* recording) noexcept { recording_ = recording; }

 private:
  friend class Recording;  // sessions, replay and store health act on the mode state (obms/recording.cpp)
  proto::Json execute(const LoopRequest& r, std::uint64_t holder);
  proto::Json set_mode(const proto::Json& body);
  proto::Json set_learning(const proto::Json& body);
  proto::Json reset_request();
  proto::Json model_object() const;
  void change_mode(Mode* next, ModeReason reason);
  void enter_safety(SafetyState state, ModeReason reason, std::string_view fault) noexcept;
  void operator_lost() noexcept;
  /// Takes a new lease epoch into account (operator_lost() for the old holder).
  void sync_lease(std::uint64_t epoch, std::uint64_t holder) noexcept;
  void zero_now() noexcept;
  void refresh_snapshot_state() noexcept;
  [[nodiscard]] std::string_view current_name() const noexcept;

  hal::Robot& robot_;
  hal::SimControl* sim_;
  common::Clock& clock_;
  Blackboard& board_;
  const Config& config_;
  ModeRegistry& modes_;
  Learner& learner_;
  store::SampleSink* sink_;
  double period_s_;
  MotionLimiter limiter_;
  TeachingPerturbation teaching_;  ///< DART-style perturbation while teaching (teleop)

  Mode* mode_ = nullptr;
  SafetyState safety_ = SafetyState::normal;
  bool learning_ = false;
  std::uint64_t lease_epoch_ = 0;
  std::uint64_t lease_holder_ = 0;
  std::vector<LoopReply> replies_;  ///< replies of one process_requests(), sent after publish
  bool need_neutral_ = true;
  std::uint64_t stop_seq_ = 0;         // seq in force at the last stop; clearing needs a newer one
  bool had_fresh_command_ = false;
  std::uint64_t lockstep_client_ = 0;
  std::string model_name_;
  Snapshot snapshot_;
  hal::SensorFrame frame_;
  OperatorInput input_;
  store::Sample sample_;
  std::function<void(std::string_view)> mode_callback_;
  Recording* recording_ = nullptr;
};

}  // namespace obms
