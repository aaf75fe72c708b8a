#pragma once
// The glue between the daemon and its sensory-motor database (PROTOCOL.md
// section 11): recording sessions over the protocol, the events the store
// keeps (mode, fault, unit, connection, model, teaching), retraining from
// logged sessions, and store health. Replay is a mode of its own
// (obms/modes/replay_mode.hpp); this object opens the session for it.
//
// Threads: the Supervisor calls every member on the control thread, with a
// ControlView (obms/control/recording_view.hpp): the learner, read only, and
// the time. Work on the file (session_list, opening a replay, retrain,
// serialising the learner for a new session) is posted to the worker; each
// completion goes to its owner: a session opened comes back here
// (session_opened), a replay opened goes to the Supervisor, which owns the
// modes. Answers are typed (obms/control/replies.hpp); the store's events
// are built in its own layer (store/event_detail.hpp, SCHEMA.md).

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/commands.hpp"
#include "obms/control/operator_lease.hpp"
#include "obms/control/recording_view.hpp"
#include "obms/control/replies.hpp"
#include "obms/control/worker.hpp"
#include "store/store.hpp"

namespace obms {

class Recording {
 public:
  /// `store` outlives this object. robot_json/world_json go into every session row.
  Recording(store::Store& store, Blackboard& board, const Config& config, std::string robot_json,
            std::string world_json);
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;

  /// The worker that runs the file work (Supervisor::set_recording); before on_start().
  void attach(Worker& worker) noexcept { worker_ = &worker; }
  /// True for the commands this object answers: session_*, replay (it opens
  /// the session to play; the Supervisor enters the mode) and retrain.
  [[nodiscard]] static bool handles(const Command& c) noexcept;
  /// One of those commands (the lease and, for replay, the mode were
  /// checked by the Supervisor). Nothing yet when the worker answers later.
  [[nodiscard]] std::optional<Answer> execute(const ControlView& view, const LoopRequest& r, Snapshot& snap);
  /// From Supervisor::start(): opens the start-up session when [store] auto_session is set.
  common::Result<void> on_start(const ControlView& view, Snapshot& snap);
  /// Every tick before publishing: events to log, store health (about once a
  /// second); `failed` asks the Supervisor to stop a moving robot.
  [[nodiscard]] StoreHealthChange on_tick(const ControlView& view, Snapshot& snap) noexcept;
  /// The lease changed hands (a control client came, left or took over).
  void on_lease_change(const ControlView& view, const OperatorLease& lease, const Snapshot& snap) noexcept;
  /// After a command ran: logs model resets and refits, new teaching settings.
  void after_command(const ControlView& view, const Command& c, bool ok, Snapshot& snap);
  /// The network was replaced by a loaded one (model_load, retrain ... load).
  void model_replaced(const ControlView& view, const Snapshot& snap);
  /// The worker opened a session (session_start, or the start-up one).
  [[nodiscard]] Answer session_opened(const ControlView& view, SessionOpened& c, Snapshot& snap);
  /// An episode begins (obms/control/supervisor_episodes.cpp): its row is
  /// queued and its id returned (the store numbers episodes over the file).
  [[nodiscard]] common::Result<store::EpisodeId> episode_begun(store::EpisodeStart episode);
  /// The episode ends (or was discarded).
  void episode_ended(store::EpisodeId id, store::EpisodeEnd end) noexcept;
  /// The store's state for status.store (any thread).
  [[nodiscard]] StoreStatus status() const;

 private:
  void log(std::string kind, std::uint64_t tick, common::Duration t, std::string detail_json) noexcept;
  void log_teaching(const ControlView& view, const Snapshot& snap, const char* cause, std::uint64_t tick);
  void log_model(const ControlView& view, const Snapshot& snap, const char* action);
  void log_compass_reference(double heading_deg, std::uint64_t tick, common::Duration t) noexcept;
  [[nodiscard]] std::optional<Answer> retrain(const LoopRequest& r, const RetrainCmd& c);
  [[nodiscard]] StoreHealthChange check_health() noexcept;
  /// An event line to every client (store_fault, store_ok).
  void broadcast(proto::ServerEvent event);

  store::Store& store_;
  Blackboard& board_;
  const Config& config_;
  const std::string robot_json_;
  const std::string world_json_;
  Worker* worker_ = nullptr;
  // Control-thread state.
  std::uint64_t logged_mode_changes_ = 0;
  std::uint64_t logged_faults_ = 0;
  std::uint32_t logged_units_ = 0;
  std::uint64_t logged_teaching_changes_ = 0;
  std::uint64_t logged_compass_references_ = 0;
  store::SessionId reference_session_ = 0;  // the session on_tick last saw (compass references)
  double reference_in_force_deg_ = 0.0;     // the compass reference of the last tick
  std::uint64_t health_countdown_ = 0;
  bool store_fault_ = false;
  std::uint64_t seen_write_failed_ = 0;
  std::uint64_t seen_dropped_ = 0;
  bool session_starting_ = false;
  // Shared with worker jobs (which may outlive a request, never this object's owner's worker).
  std::shared_ptr<std::atomic<bool>> retrain_running_ = std::make_shared<std::atomic<bool>>(false);
  std::atomic<bool> fault_flag_{false};
};

}  // namespace obms
