#pragma once
// The glue between the daemon and its sensory-motor database (PROTOCOL.md
// section 11): recording sessions over the protocol, the events the store
// keeps (mode, fault, unit, connection, model, teaching), retraining from
// logged sessions, and store health. Replay is a mode of its own
// (obms/modes/replay_mode.hpp); this object opens the session for it.
//
// Threads: the Supervisor calls every member on the control thread. Work on
// the file (session_list, opening a replay, retrain, serialising the learner
// for a new session) is posted to the Supervisor's worker, whose typed
// completions come back through Supervisor::process_requests().

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/commands.hpp"
#include "obms/control/operator_lease.hpp"
#include "obms/control/worker.hpp"
#include "proto/codec.hpp"
#include "store/store.hpp"

namespace obms {

class Supervisor;

class Recording {
 public:
  /// `store` outlives this object. robot_json/world_json go into every session row.
  Recording(store::Store& store, Blackboard& board, const Config& config, std::string robot_json,
            std::string world_json);
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;

  /// True for the commands this object answers (session_*, replay*, retrain).
  [[nodiscard]] static bool handles(const Command& c) noexcept;
  /// One of those commands (the lease was checked by the Supervisor).
  [[nodiscard]] std::optional<common::Result<proto::Json>> execute(Supervisor& sup, const LoopRequest& r);
  /// From Supervisor::start(): opens the start-up session when [store] auto_session is set.
  common::Result<void> on_start(Supervisor& sup, Snapshot& snap);
  /// Every tick before publishing: events to log, store health (about once a second).
  void on_tick(Supervisor& sup, Snapshot& snap) noexcept;
  /// The lease changed hands (a control client came, left or took over).
  void on_lease_change(Supervisor& sup, const OperatorLease& lease, const Snapshot& snap) noexcept;
  /// After a command ran: logs model resets and refits, new teaching settings.
  void after_command(Supervisor& sup, const Command& c, bool ok, Snapshot& snap);
  /// The network was replaced by a loaded one (model_load, retrain ... load).
  void model_replaced(Supervisor& sup, const Snapshot& snap);
  /// Completions of the jobs posted by execute().
  [[nodiscard]] common::Result<proto::Json> complete(Supervisor& sup, SessionOpened& c, Snapshot& snap);
  [[nodiscard]] common::Result<proto::Json> complete(Supervisor& sup, ReplayOpened& c);
  /// The status object's "store" member (any thread).
  [[nodiscard]] proto::Json status_json() const;
  /// Broadcasts an event line to every client (replay_end, store_fault, ...).
  void broadcast(proto::Json event);

 private:
  void log(std::string kind, std::uint64_t tick, common::Duration t, proto::Json detail) noexcept;
  void log_teaching(Supervisor& sup, const Snapshot& snap, const char* cause, std::uint64_t tick);
  void log_model(Supervisor& sup, const Snapshot& snap, const char* action);
  void log_compass_reference(double heading_deg, std::uint64_t tick, common::Duration t) noexcept;
  std::optional<common::Result<proto::Json>> retrain(Supervisor& sup, const LoopRequest& r, const RetrainCmd& c);
  void check_health(Supervisor& sup) noexcept;

  store::Store& store_;
  Blackboard& board_;
  const Config& config_;
  const std::string robot_json_;
  const std::string world_json_;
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
