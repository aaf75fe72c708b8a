#pragma once
// The Management and supervision level's core, run by the control thread:
// tick() is one control cycle (HAL read, safety checks, the operator gate,
// the active mode's step, limits, HAL write, publish, store), and
// process_requests() executes the typed commands and the worker's
// completions between ticks. Each rule has one owner:
//   mode and safety state  -> ModeMachine   (obms/control/mode_machine.hpp)
//   operator's commands    -> OperatorGate  (obms/control/operator_gate.hpp)
//   the lease as seen here -> OperatorLease (obms/control/operator_lease.hpp)
//   motion limits          -> MotionLimiter (obms/control/limits.hpp)
//   file and database work -> Worker        (obms/control/worker.hpp)
//   sessions, store health -> Recording     (obms/control/recording.hpp)
// Tests drive tick() and process_requests() directly with a FakeRobot and a
// SimClock (tests/obms/harness.hpp).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "hal/sim_control.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/limits.hpp"
#include "obms/control/odometry.hpp"
#include "obms/control/mode_machine.hpp"
#include "obms/control/operator_gate.hpp"
#include "obms/control/operator_lease.hpp"
#include "obms/control/power_monitor.hpp"
#include "obms/control/recording_view.hpp"
#include "obms/control/worker.hpp"
#include "obms/learner.hpp"
#include "obms/modes/perturbation.hpp"
#include "obms/modes/registry.hpp"
#include "store/sample.hpp"

namespace obms {

class Recording;
class ReplayMode;

/// What executing a command gave: a result or error to send now, or nothing
/// yet (the worker answers later, through a completion).
using Outcome = std::optional<Answer>;

class Supervisor {
 public:
  /// Everything it drives; all references outlive the Supervisor. `sim` is
  /// null on real hardware, `sink` null without a database.
  Supervisor(hal::Robot& robot, hal::SimControl* sim, common::Clock& clock, Blackboard& board, const Config& config,
             ModeRegistry& modes, Learner& learner, store::SampleSink* sink);
  ~Supervisor();
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  /// Configures and activates the robot, loads [model] load_at_start, and
  /// publishes the first snapshot (mode idle). Errors name the device/file.
  [[nodiscard]] common::Result<void> start();
  /// Applies a lease change (operator lost: wheels zeroed, lock-step off),
  /// then executes every queued command and worker completion (replies go to
  /// the blackboard). Cheap when nothing changed: the loop calls it while it waits.
  void process_requests();
  /// One control cycle at clock.now().
  void tick() noexcept;
  /// Between ticks, with the real clock only (ControlLoop::run_real; the
  /// lock-step loop never calls it, so a step's commands still apply at the
  /// step's tick): writes the operator's newest drive to the wheels at once,
  /// under the tick's rules (the gate's deadman, neutral latch and stale
  /// rules, the mode's drive policy, the speed clip, the slew over the time
  /// really elapsed since the last write). Nothing is written when the
  /// command is not new (its seq was written already), when the mode takes
  /// no operator commands, or when the robot is stopped. Learning, the
  /// mode's step and the sample stay with the tick. Returns how long to wait
  /// before calling again when the write rate bound (kMinWriteGap after any
  /// HAL write) held the write back; nullopt when done.
  [[nodiscard]] std::optional<common::Duration> write_on_arrival() noexcept;
  /// The least time between a HAL write and an arrival write after it: a
  /// flood of drives gives at most one write per gap (500 per second), so
  /// that a serial or CAN motor board's link is never flooded.
  static constexpr common::Duration kMinWriteGap = std::chrono::milliseconds(2);
  /// Wheels to zero, robot deactivated (shutdown).
  void stop() noexcept;

  [[nodiscard]] std::uint64_t ticks() const noexcept { return snapshot_.tick; }
  /// Client lock-stepping the loop (0 = none).
  [[nodiscard]] std::uint64_t lockstep_client() const noexcept { return lockstep_client_; }
  /// Current mode name (estop/fault included).
  [[nodiscard]] std::string_view mode_name() const noexcept { return machine_.name(); }
  [[nodiscard]] const Snapshot& snapshot() const noexcept { return snapshot_; }
  [[nodiscard]] double period_s() const noexcept { return period_s_; }
  /// Called on every mode change with the new mode name (sd_notify STATUS=).
  void on_mode_change(std::function<void(std::string_view)> callback) { machine_.on_change(std::move(callback)); }
  [[nodiscard]] const TeachingPerturbation& teaching() const noexcept { return teaching_; }
  /// Attaches the database glue (obms/control/recording.hpp) and its replay
  /// mode; before start(). Null = no database.
  void set_recording(Recording* recording, ReplayMode* replay) noexcept;

  /// Adopts a model read by the worker (model_load, retrain ... load).
  [[nodiscard]] common::Result<void> adopt_model(learn::Model model, const std::string& name, const std::string& path);

 private:
  // obms/control/supervisor_commands.cpp: one function per command.
  Outcome execute(const LoopRequest& r, bool is_holder);
  Outcome run(const SetModeCmd& c);
  Outcome run(const SetLearningCmd& c);
  Outcome run(const EstopCmd& c, const LoopRequest& r, bool is_holder);
  Outcome run(const ResetCmd& c);
  Outcome run(const ModelSaveCmd& c, const LoopRequest& r);
  Outcome run(const ModelLoadCmd& c, const LoopRequest& r);
  Outcome run(const ModelResetCmd& c);
  Outcome run(const ModelConsolidateCmd& c);
  Outcome run(const LockstepCmd& c, const LoopRequest& r);
  Outcome run(const OdometryResetCmd& c);
  Outcome run(const SimPlaceCmd& c);
  Outcome run(const SimNoiseCmd& c);
  Outcome run(const SimReseedCmd& c);
  // obms/control/supervisor_episodes.cpp: the episodes' rules.
  Outcome run(const EpisodeStartCmd& c);
  Outcome run(const EpisodeEndCmd& c);
  /// What the open episode forbids of `c` (set_mode to another kind's mode,
  /// set_learning against the kind, model_reset/model_load); none = allowed.
  [[nodiscard]] std::optional<ReplyError> episode_forbids(const Command& c) const;
  /// Opens an episode from the next tick on (its learner snapshot when it learns).
  [[nodiscard]] common::Result<EpisodeRecord> open_episode(EpisodeKind kind, std::optional<std::int64_t> parent,
                                                           std::string note, std::string operator_name);
  /// Closes the open episode at the last tick; `discard` puts the network
  /// back to the episode's start first.
  [[nodiscard]] common::Result<EpisodeRecord> close_episode(EpisodeOutcome outcome, std::string reason,
                                                            const std::string& note, bool discard);
  /// The operator took over the open trial (set_mode teleop, or a drive
  /// command overriding the network): the trial ends failed, a correction
  /// with learning on begins. The correction, or an error from the store.
  [[nodiscard]] common::Result<EpisodeRecord> take_over_trial();
  /// The event announcing an episode's start or end, sent after the next publish.
  void announce_episode(const EpisodeRecord& e, bool ended);
  void send_pending_events();
  void complete(Completion& c);
  /// What the Recording may read of this thread's state (recording.hpp).
  [[nodiscard]] ControlView recording_view() const { return ControlView{learner_, clock_.now()}; }
  /// The store stopped recording: a moving robot stops (PROTOCOL.md 11.3).
  void stop_for_store_fault() noexcept;
  /// Enters replay with an opened session (idle only).
  [[nodiscard]] Answer begin_replay(std::shared_ptr<store::Replayer> replayer);
  /// Ends a replay in progress (replay_stop); the replayed count, or an error.
  [[nodiscard]] Answer end_replay();
  void answer(const ReplyTo& to, Answer answer);
  [[nodiscard]] ModelResult model_object();

  void enter_safety(SafetyState state, ModeReason reason, std::string_view fault) noexcept;
  void operator_lost() noexcept;
  /// Applies the blackboard's lease; true when it changed hands.
  bool sync_lease(std::uint64_t epoch, std::uint64_t holder) noexcept;
  void zero_now() noexcept;
  /// Writes cmd to the robot at `now` and notes it (written_, wheel_cmd_t).
  [[nodiscard]] hal::Status write_wheels(const hal::WheelCommand& cmd, common::Duration now) noexcept;
  /// [s] the time the slew limit may use for a write at `now` (`at_tick`: the
  /// tick's, else an arrival write): one period for a tick after a tick's
  /// write, else the time really elapsed since the last write (never more
  /// than one period), so that the writes of one period together never
  /// accelerate more than one period's worth.
  [[nodiscard]] double slew_time_s(common::Duration now, bool at_tick) const noexcept;
  void refresh_snapshot_state() noexcept;
  /// True for a mode that moves the robot on its own (autonomous): one the
  /// [power] rules refuse at the critical level.
  [[nodiscard]] static bool drives_itself(const Mode& mode) noexcept {
    return mode.moves() && mode.drive_policy() != DrivePolicy::operator_drives;
  }
  /// `target` scaled down (turning kept) to the [power] speed cap, if one is in force.
  [[nodiscard]] hal::WheelCommand power_capped(const hal::WheelCommand& target) const noexcept;
  void record_sample(const StepResult& out, const std::optional<hal::WheelCommand>& op_cmd,
                     const hal::WheelCommand& cmd, const std::optional<hal::WheelCommand>& taught) noexcept;

  hal::Robot& robot_;
  hal::SimControl* sim_;
  common::Clock& clock_;
  Blackboard& board_;
  const Config& config_;
  Learner& learner_;
  store::SampleSink* sink_;
  double period_s_;
  ModeMachine machine_;
  OperatorGate gate_;
  OperatorLease lease_;
  MotionLimiter limiter_;
  PowerMonitor power_;  // the [power] rules: the battery level, the teleop cap, autonomous refused
  Odometry odometry_;  // the pose estimate (telemetry pose), updated every tick the robot is read
  TeachingPerturbation teaching_;  ///< DART-style perturbation while teaching (teleop)
  bool learning_ = false;
  std::vector<LoopReply> replies_;  ///< replies of one process_requests(), sent after publish
  std::uint64_t lockstep_client_ = 0;
  std::string model_name_;
  Snapshot snapshot_;
  hal::SensorFrame frame_;
  OperatorInput input_;
  store::Sample sample_;
  // The HAL writes: what was written last and when (ticks and arrival writes alike).
  hal::WheelCommand written_{};
  common::Duration written_t_{0};       ///< [ns] control-clock time of the last write
  common::Duration written_since_{0};   ///< [ns] when written_ was first written (Snapshot::wheel_cmd_t)
  bool wrote_between_ticks_ = false;    ///< the last write was an arrival write
  std::uint64_t written_epoch_ = 0;     ///< lease and seq of the operator command last written (0 = none)
  std::uint64_t written_seq_ = 0;
  const Mode* tick_mode_ = nullptr;     ///< the mode that ran the last tick (its perturbation may be held)
  Recording* recording_ = nullptr;
  ReplayMode* replay_ = nullptr;
  // The open episode (snapshot_.episode shows it): its record so far, and
  // the network at its start when it learns (the state a discard returns to).
  std::optional<EpisodeRecord> episode_;
  std::optional<learn::Model> episode_start_model_;
  std::string episode_operator_;
  std::int64_t next_local_episode_ = 1;  ///< episode ids without a database
  std::vector<proto::ServerEvent> pending_events_;  ///< episode events, sent after publish
  std::unique_ptr<Worker> worker_;  // last: joined first, before what its completions refer to
};

}  // namespace obms
