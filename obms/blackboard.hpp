#pragma once
// The blackboard: the paper's global data structure, and the ONE object
// shared between obms's threads (DESIGN.md). Everything crosses under its
// single mutex, by copy:
//   control -> io : the Snapshot of the last tick (telemetry, status) and
//                   replies to requests the control loop executed;
//   io -> control : the operator's latest drive command, the lease, lock-step
//                   acknowledgements and requests for the control loop.
// The cyclic path (publish, operator_input) copies flat values and never
// allocates; only requests (rare, management) carry heap data.

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "hal/robot.hpp"
#include "obms/control/commands.hpp"
#include "obms/control/power_monitor.hpp"
#include "obms/control/replies.hpp"
#include "obms/control/safety_state.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"

namespace obms {

/// Why the mode last changed (PROTOCOL.md section 9, event "mode").
enum class ModeReason : std::uint8_t {
  start, request, bumper, estop_request, board_estop, hal_fault, reset, operator_lost, replay, replay_end, store_fault,
  battery_critical
};
/// Wire name of a reason.
[[nodiscard]] const char* to_string(ModeReason r) noexcept;

/// A fixed-capacity string, so a Snapshot stays a flat value.
template <std::size_t N>
struct FixedString {
  std::array<char, N> chars{};
  /// Copies s, truncated to N-1 bytes.
  void set(std::string_view s) noexcept {
    const std::size_t n = s.size() < N - 1 ? s.size() : N - 1;
    for (std::size_t i = 0; i < n; ++i) chars[i] = s[i];
    chars[n] = '\0';
  }
  /// The stored text.
  [[nodiscard]] std::string_view view() const noexcept { return std::string_view(chars.data()); }
  [[nodiscard]] bool empty() const noexcept { return chars[0] == '\0'; }
};

/// Everything the last control tick knew, for telemetry and status.
struct Snapshot {
  std::uint64_t tick = 0;                 ///< ticks completed
  common::Duration t{0};                  ///< [ns] control-clock time of the tick
  FixedString<24> mode;                   ///< current state's wire name (for display and the wire only)
  SafetyState safety = SafetyState::normal;  ///< estop/fault: stopped, whatever the mode (ModeMachine::safety)
  ModeFlags mode_flags;                   ///< what the active mode declares, as it applies now (ModeMachine::flags)
  FixedString<24> previous_mode;          ///< mode before the last change
  ModeReason mode_reason = ModeReason::start;  ///< why it last changed
  std::uint64_t mode_changes = 0;         ///< counts mode changes (io emits events on change)
  bool learning = false;                  ///< learning flag
  hal::SensorFrame frame;                 ///< the frame read this tick
  std::optional<hal::Pose2D> pose;        ///< odometry (obms/control/odometry.hpp), once a frame was read
  hal::WheelCommand wheel_cmd;            ///< [rad/s] last written to the wheels (by this tick, or since it between ticks)
  /// [ns] control-clock time wheel_cmd was first written: at this tick, or
  /// earlier when a drive's arrival or the operator's loss wrote it between
  /// ticks (or earlier ticks wrote the same); telemetry wheel_cmd_t. None
  /// before the first write.
  std::optional<common::Duration> wheel_cmd_t;
  std::optional<hal::WheelCommand> operator_cmd;  ///< [rad/s] operator command in force
  std::optional<std::array<double, 2>> learner_out;  ///< [rad/s] network output this tick
  bool deadman = false;                   ///< deadman has zeroed the wheels
  std::uint64_t deadman_trips = 0;        ///< counts deadman trips
  bool neutral_required = false;          ///< waiting for a neutral command
  std::uint64_t neutral_lease_epoch = 0;  ///< the lease the neutral latch refers to (OperatorGate::lease_epoch)
  std::uint64_t neutral_first_seq = 0;    ///< while latched: a neutral command with this seq or later clears it
  bool intervention = false;              ///< operator overriding the network
  std::optional<std::uint64_t> last_applied_seq;  ///< seq of the last applied command
  FixedString<160> fault;                 ///< HAL fault message, empty when none
  std::uint64_t faults = 0;               ///< counts fault entries
  PowerStatus power;                      ///< the battery and the [power] rules' level (PowerMonitor)
  std::uint32_t units = 0;                ///< network size
  std::uint64_t observations = 0;         ///< samples the network has seen
  std::uint32_t network_inputs = 0;       ///< network input dimension
  std::uint64_t samples_used = 0;         ///< observations that trained the network (status.model)
  std::uint64_t kept_samples = 0;         ///< samples kept for model_consolidate
  bool mirror = false;                    ///< each observation is also learned mirrored
  FixedString<16> input_kind;             ///< "sonar" or "sonar+compass" (Learner::input_kind)
  FixedString<129> model_name;            ///< last saved/loaded model name (at most 128 bytes)
  std::uint64_t lockstep_client = 0;      ///< client id lock-stepping the loop, 0 = none
  /// The lease epoch the control thread has applied (operator-lost rule
  /// and all): a new holder's requests wait for it (obms/net/session.hpp).
  std::uint64_t lease_epoch = 0;
  std::int64_t session_id = 0;            ///< recording session open, 0 = none (obms/recording.hpp)
  /// [rad/s] teaching perturbation added to the target this tick (before the
  /// limits), if any (obms/modes/perturbation.hpp).
  std::optional<hal::WheelCommand> perturbation;
  /// The teaching perturbation's settings in force ([teaching], set_learning).
  TeachingSettings teaching;
  OpenEpisode episode;                    ///< the open episode (id 0 = none; PROTOCOL.md section 7.2)
  EpisodeCounts episodes;                 ///< episodes ended since start
  /// A replay in progress (PROTOCOL.md section 11.2): what the shown sample was.
  struct Replay {
    bool active = false;                  ///< telemetry shows a logged session
    std::int64_t session = 0;             ///< session played
    std::uint64_t tick = 0;               ///< recorded tick of the shown sample
    common::Duration t{0};                ///< [ns] recorded control-clock time
    FixedString<24> mode;                 ///< recorded mode
    double rate = 0.0;                    ///< playback rate, 0 = as fast as possible
    std::uint64_t played = 0;             ///< samples shown or passed
    std::uint64_t samples = 0;            ///< samples in the session
  } replay;
};

/// The network as a snapshot shows it: one builder for status.model and
/// the model requests' results, so the two cannot drift apart.
[[nodiscard]] ModelSummary model_summary(const Snapshot& s);

/// The operator's side, written by io, read by control.
struct OperatorInput {
  std::uint64_t lease_epoch = 0;          ///< increments on every lease change
  std::uint64_t holder = 0;               ///< client id of the lease holder, 0 = none
  bool has_command = false;               ///< a command was received on this lease
  hal::WheelCommand command;              ///< [rad/s] latest command
  std::uint64_t seq = 0;                  ///< its seq
  common::Duration received_t{0};         ///< [ns] control-clock time it arrived
  bool neutral_seen = false;              ///< a neutral command was received on this lease
  std::uint64_t neutral_seq = 0;          ///< seq of the latest neutral command
};

/// A request the control loop executes, already decoded by the io thread
/// (obms/net/request_decoder.hpp): the control thread never sees JSON.
struct LoopRequest {
  std::uint64_t client_id = 0;            ///< who asked (the reply goes there)
  bool lease_holder = false;              ///< whether it held the lease when asking
  std::optional<std::uint64_t> id;        ///< request id to echo
  Command command;                        ///< what to do
};

/// What the control loop sends back: the answer to one request, or an event
/// for every client. Every LoopRequest is answered by exactly one LoopReply
/// to its client; the io thread encodes it (obms/net/reply_encoder.hpp) and
/// sends nothing when the request had no id and succeeded.
struct LoopReply {
  std::uint64_t client_id = 0;      ///< recipient; 0 = an event for every client
  std::optional<std::uint64_t> id;  ///< the request id to echo
  std::variant<Answer, proto::ServerEvent> body;
};

/// What Blackboard::post_drive() did with a drive command.
enum class DriveVerdict : std::uint8_t {
  accepted,          ///< stored: the operator's command from now on (written on arrival with the real clock, else at the next tick)
  not_holder,        ///< the client does not hold the lease: ignored
  stale,             ///< seq not greater than the last accepted one on this lease: dropped
  neutral_required,  ///< not neutral while the neutral latch is set: refused, nothing stored
};

class Blackboard {
 public:
  /// Called (from the control thread) after publish() and push_reply(), to
  /// wake the io thread. Set once before the threads start; must not block.
  void set_waker(std::function<void()> waker) { waker_ = std::move(waker); }

  // --- control -> io
  /// Publishes the snapshot of a finished tick and wakes io.
  void publish(const Snapshot& s) noexcept;
  /// Copies the latest snapshot out.
  void latest(Snapshot& out) const noexcept;
  /// The latest tick's control-clock time and ground-truth pose (none
  /// before the first simulated frame): the simulated camera's pose,
  /// copied under the lock without the rest of the snapshot.
  [[nodiscard]] std::optional<std::pair<common::Duration, hal::Pose2D>> latest_truth() const;
  /// Queues a reply for a client and wakes io.
  void push_reply(LoopReply reply);
  /// Takes every queued reply (io thread).
  std::deque<LoopReply> take_replies();

  // --- io -> control
  /// A new lease (holder 0 = none). Forgets the previous holder's command.
  /// Returns its epoch (Snapshot::lease_epoch shows when control applied it).
  std::uint64_t set_lease(std::uint64_t holder);
  /// The current lease epoch and holder.
  [[nodiscard]] std::pair<std::uint64_t, std::uint64_t> lease() const;
  /// Stores a drive command from `client_id` received at control time t,
  /// unless it is refused (DriveVerdict): a refused command changes nothing.
  /// `neutral`: the command is within the neutral band (both wheels ~ 0).
  /// A command is refused with neutral_required exactly when the operator
  /// gate, as last published, would not apply it (PROTOCOL.md section 6).
  [[nodiscard]] DriveVerdict post_drive(std::uint64_t client_id, std::uint64_t seq, const hal::WheelCommand& cmd,
                                        common::Duration t, bool neutral);
  /// Copies the operator's side out (control thread).
  void operator_input(OperatorInput& out) const noexcept;
  /// Whether an accepted drive wakes the control thread (the real clock's
  /// loop writes it on arrival; the lock-step loop takes it at the next tick
  /// and is not woken for it). Off until the loop turns it on.
  void set_wake_on_drive(bool on) noexcept;
  /// Control thread: true once if a drive was accepted since the last call
  /// (with wake_on_drive on). Drives accepted while one is pending coalesce
  /// into this one flag and one wake-up: the mailbox holds only the latest.
  [[nodiscard]] bool take_drive_arrival() noexcept;
  /// Queues a request for the control loop and wakes it.
  void push_request(LoopRequest request);
  /// Takes the queued requests up to the first queued lock-step
  /// acknowledgement, which then counts (control thread).
  std::deque<LoopRequest> take_requests();
  /// Lock-step acknowledgement: the client is done with `tick`.
  void ack_tick(std::uint64_t client_id, std::uint64_t tick);
  /// The highest acknowledged tick of `client_id` (0 when none).
  [[nodiscard]] std::uint64_t acked_tick(std::uint64_t client_id) const;
  /// Wakes the control loop without a request (a worker completion is ready).
  void wake_control() noexcept;
  /// Asks the control loop to stop (and wakes it).
  void request_stop();
  /// True once request_stop() was called.
  [[nodiscard]] bool stop_requested() const;
  /// Control thread: waits until a request, an ack, a lease change, a stop
  /// or (with wake_on_drive) a drive arrives, or until `timeout` of real
  /// time passed. Returns at once if one is pending. A pending drive arrival
  /// stays pending until take_drive_arrival().
  void wait_for_input(std::chrono::nanoseconds timeout);
  /// As wait_for_input, until the absolute time `deadline` of the steady
  /// clock. libstdc++ waits with pthread_cond_clockwait(CLOCK_MONOTONIC) on
  /// the absolute time itself (a futex with an absolute hrtimer, like
  /// clock_nanosleep(TIMER_ABSTIME)), so the wake-up is not shifted by the
  /// time spent computing a relative timeout (issue 15).
  void wait_for_input_until(std::chrono::steady_clock::time_point deadline);

 private:
  void wake_io() noexcept;

  mutable std::mutex mutex_;
  std::condition_variable control_cv_;
  Snapshot snapshot_;
  std::deque<LoopReply> replies_;
  OperatorInput input_;
  /// A lock-step acknowledgement queued behind the requests sent before it.
  struct StepAck {
    std::uint64_t client_id = 0;
    std::uint64_t tick = 0;
  };
  void apply_ack(const StepAck& ack);
  std::deque<std::variant<LoopRequest, StepAck>> requests_;
  std::uint64_t ack_client_ = 0;
  std::uint64_t acked_tick_ = 0;
  bool input_pending_ = false;
  bool wake_on_drive_ = false;
  bool drive_arrived_ = false;  // an accepted drive the control thread has not taken (coalesced)
  bool stop_ = false;
  std::function<void()> waker_;
};

}  // namespace obms
