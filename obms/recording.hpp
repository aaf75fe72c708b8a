#pragma once
// The glue between obms and its sensory-motor database (issue 6, PROTOCOL.md
// section 11): recording sessions over the protocol, replay of a logged
// session as live telemetry, retraining from logged sessions, store health.
//
// Threads: the control thread calls the Supervisor hooks (execute, on_tick,
// after_request); anything that reads or trains from the file (session_list,
// loading a replay, retrain) runs on one small worker thread owned here, so
// neither the control loop nor the io thread waits on SQLite or on training.
// The worker answers through the blackboard (push_reply, or an internal loop
// request when the control loop must finish the job).

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "store/sample.hpp"
#include "store/store.hpp"
#include "proto/codec.hpp"

namespace obms {

class Supervisor;

class Recording {
 public:
  /// `store` outlives this object. robot_json/world_json go into every session row.
  Recording(store::Store& store, Blackboard& board, const Config& config, std::string robot_json,
            std::string world_json);
  /// Stops the worker (a running retrain finishes first).
  ~Recording();
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;

  /// True for the request types this object answers.
  [[nodiscard]] static bool handles(std::string_view type) noexcept;
  /// Control thread: one recording request (PROTOCOL.md 11.1). Returns the
  /// result, an error object, or deferred_reply() when the worker answers.
  proto::Json execute(Supervisor& sup, const LoopRequest& r, bool is_holder);
  /// Control thread, from Supervisor::start(): opens the start-up session
  /// when [store] auto_session is set.
  common::Result<void> on_start(Supervisor& sup);
  /// Control thread, every tick before publishing: replay overlay, events
  /// to log, store health (about once a second).
  void on_tick(Supervisor& sup) noexcept;
  /// Control thread, after a request ran: logs model resets/loads.
  void after_request(Supervisor& sup, const LoopRequest& r, bool failed);
  /// A replay is in progress (mode "replay").
  [[nodiscard]] bool replaying() const noexcept { return replay_.active; }
  /// `set_mode` during a replay: idle ends it, anything else is illegal.
  proto::Json set_mode_in_replay(Supervisor& sup, const proto::Json& body);
  /// The status object's "store" member (any thread).
  [[nodiscard]] proto::Json status_json() const;

  /// Marker result: the reply is sent later by the worker.
  [[nodiscard]] static proto::Json deferred_reply();
  /// True when `result` is deferred_reply().
  [[nodiscard]] static bool is_deferred(const proto::Json& result) noexcept;

 private:
  struct ReplayState {
    bool active = false;
    std::int64_t session = 0;
    double rate = 0.0;
    std::vector<store::Sample> samples;
    std::size_t next = 0;  // next sample to show
    std::optional<common::Duration> origin;  // control time of the first replay tick
  };

  void post(std::function<void()> job);
  void worker_main();
  void reply_later(std::uint64_t client, std::optional<std::uint64_t> id, proto::Json result);
  void error_later(std::uint64_t client, std::optional<std::uint64_t> id, const common::Error& error);
  void broadcast(proto::Json event);
  void log(std::string kind, std::uint64_t tick, common::Duration t, proto::Json detail) noexcept;
  proto::Json start_session(Supervisor& sup, std::string operator_name, std::string note);
  proto::Json begin_replay(Supervisor& sup, const LoopRequest& r, bool is_holder);
  proto::Json retrain_request(Supervisor& sup, const LoopRequest& r);
  proto::Json finish_retrain_load(Supervisor& sup, const LoopRequest& r, bool is_holder);
  void end_replay(Supervisor& sup, const char* reason, ModeReason mode_reason) noexcept;
  void log_model(Supervisor& sup, const char* action);
  void log_teaching(Supervisor& sup, const char* cause, std::uint64_t tick);

  store::Store& store_;
  Blackboard& board_;
  const Config& config_;
  const std::string robot_json_;
  const std::string world_json_;

  // Control-thread state.
  ReplayState replay_;
  std::uint64_t logged_mode_changes_ = 0;
  std::uint64_t logged_faults_ = 0;
  std::uint64_t lease_epoch_ = 0;
  std::uint32_t logged_units_ = 0;
  std::uint64_t logged_teaching_changes_ = 0;
  std::uint64_t health_countdown_ = 0;
  bool store_fault_ = false;
  std::uint64_t seen_write_failed_ = 0;
  std::uint64_t seen_dropped_ = 0;

  // Replay loaded by the worker, handed to the control thread.
  std::mutex pending_mutex_;
  std::optional<ReplayState> pending_replay_;

  std::atomic<bool> retrain_running_{false};
  std::atomic<bool> fault_flag_{false};

  // Worker.
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stop_ = false;
  std::thread worker_;  // last: started after everything above exists
};

}  // namespace obms
