#pragma once
// The sensory-motor database writer (DESIGN.md, thread "store").
//
// The control loop hands every tick's Sample to offer(), which copies it into
// a lock-free single-producer ring and returns at once; it never waits on a
// lock or on the disk. One writer thread drains the ring and the command
// queue (sessions, events, models) into SQLite in batched transactions
// (every max_batch_samples samples or every commit_interval, whichever comes
// first), on a WAL database with synchronous=NORMAL, reusing prepared
// statements. A kill -9 loses at most the uncommitted batch (about
// commit_interval of samples) and leaves a consistent file.
//
// Failures never throw into the caller: a full queue is counted (and logged
// and recorded as a "store_overflow" event). A batch that fails because
// another connection holds the lock (SQLITE_BUSY / SQLITE_LOCKED, code
// db_locked) is rolled back and replayed from the writer's own copy with
// bounded exponential backoff (StoreOptions::retry_*); only when the retries
// are exhausted, or at once for any other failure, is the batch counted as
// lost and its error kept readable through stats()/last_error(), so obms can
// tell clients and keep the robot safe. The writer retries on its own
// thread: offer() stays wait-free meanwhile, samples keep queuing in the
// ring, and once the ring is full they are refused and counted as overflow. Ids of sessions and models are assigned
// by the Store at the call, so no call waits for the writer; one Store per
// file at a time (readers may run beside it, see reader.hpp).

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "hal/robot.hpp"
#include "store/sample.hpp"
#include "store/sqlite.hpp"

namespace store {

/// Row id of a session in the sessions table.
using SessionId = std::int64_t;
/// Row id of a model in the models table.
using ModelId = std::int64_t;

/// Tuning of the writer; the defaults suit a 50-100 Hz control loop.
struct StoreOptions {
  std::size_t queue_capacity = 8192;  ///< samples the ring holds (rounded up to a power of two)
  std::size_t max_batch_samples = 4096;  ///< commit after this many samples [samples]
  std::chrono::milliseconds commit_interval{250};  ///< commit at least this often while samples arrive
  std::chrono::milliseconds idle_poll{2};  ///< writer's sleep when the ring is empty
  int busy_timeout_ms = 1000;  ///< how long to wait for a lock held by another process [ms]
  std::int64_t max_page_count = 0;  ///< PRAGMA max_page_count: a size cap in pages, 0 = none
  std::size_t event_queue_capacity = 4096;  ///< pending commands/events before log_event() refuses
  /// Replays of a batch that failed on a lock (db_locked) before it is given
  /// up and reported; 0 = report the first failure. Each attempt may also
  /// wait up to busy_timeout_ms inside SQLite.
  int retry_attempts = 4;
  int retry_initial_backoff_ms = 100;  ///< wait before the first replay [ms]; doubled per attempt
  int retry_max_backoff_ms = 2000;     ///< cap of the doubled wait [ms]
  /// How the writer waits between replays; empty = std::this_thread::sleep_for.
  /// Tests inject one that releases a lock at a chosen attempt instead of
  /// racing a real timer.
  std::function<void(std::chrono::milliseconds)> retry_sleep;
  /// Camera frames (schema 6, table camera_frames): the JPEG bytes the file
  /// may hold over all its sessions, counting those already in it when it
  /// was opened; 0 = no limit ([camera] record_budget_mb).
  std::uint64_t frame_budget_bytes = 0;
  std::size_t frame_queue_capacity = 16;  ///< frames waiting for the writer before offer_frame() refuses
};

/// One camera frame to record (camera_frames table, SCHEMA.md).
struct FrameRecord {
  std::optional<std::uint64_t> tick;  ///< the newest control tick published when it was captured
  common::Duration capture_t{0};      ///< [ns] control-clock time the image shows
  std::uint32_t width = 0;            ///< [px]
  std::uint32_t height = 0;           ///< [px]
  std::string format = "jpeg";        ///< how `data` is encoded (obms writes "jpeg": a baseline JFIF image)
  std::optional<std::array<double, 4>> intrinsics;  ///< fx, fy, cx, cy [px] of the pinhole, when known
  std::string data;                   ///< the encoded image
};

/// What offer_frame() did with a frame.
enum class FrameOffer : std::uint8_t {
  queued,      ///< it will be written with the next batch
  no_session,  ///< no session is open: not recorded
  budget,      ///< recording it would pass frame_budget_bytes: not recorded (nor any later one)
  queue_full,  ///< frame_queue_capacity frames wait already: this one is dropped (counted)
};

/// What a new session records about itself (sessions table).
struct SessionStart {
  std::string operator_name;  ///< lease holder or user name; may be empty
  std::string note;           ///< free text
  std::string robot_json = "{}";    ///< RobotDescription as JSON
  std::string world_json = "{}";    ///< world configuration (file, name, seed) as JSON
  std::string learner_json = "{}";  ///< learner parameters and normalisation in force (JSON), for retrain
  std::optional<ModelId> initial_model_id;  ///< model the learner started from (none = fresh network)
  common::Duration start_t{0};  ///< [ns] control-clock time at start
};

/// One row of the events table. kind is one of the documented kinds
/// (SCHEMA.md: "mode", "estop", "unit", "fault", "connection", "model",
/// "store_overflow", "store_error", "note") or a user kind.
struct Event {
  std::string kind;                  ///< what happened
  common::Duration t{0};             ///< [ns] control-clock time
  std::optional<std::uint64_t> tick; ///< control tick, when known
  std::string detail_json = "{}";    ///< JSON object with the details
};

/// A snapshot of a network (models table).
struct ModelRecord {
  std::string name;        ///< free text, e.g. "after teleop lap 2"
  std::string model_json;  ///< the model as learn/ writes it (JSON text)
  std::uint32_t units = 0; ///< hidden units in the network
  std::vector<SessionId> trained_on;  ///< sessions whose samples trained it
  std::optional<SessionId> session_id;  ///< session during which it was saved, if any
};

/// Row id of an episode in the episodes table (schema 4).
using EpisodeId = std::int64_t;

/// What an episode records when it starts (episodes table, SCHEMA.md).
struct EpisodeStart {
  std::string kind;            ///< "demonstration", "trial", "correction" or "reset"
  std::optional<EpisodeId> parent;  ///< correction: the trial it took over
  std::string operator_name;   ///< who started it ('' = unknown)
  std::string note;            ///< free text given at the start
  std::uint64_t start_tick = 0;  ///< first control tick of the episode
  common::Duration start_t{0};   ///< [ns] control-clock time of that tick
  std::optional<hal::Pose2D> start_pose;  ///< the daemon's odometry at the start
  std::uint32_t units_start = 0;  ///< network size at the start
};

/// What an episode records when it ends.
struct EpisodeEnd {
  std::uint64_t end_tick = 0;  ///< last control tick of the episode
  common::Duration end_t{0};   ///< [ns] control-clock time of that tick
  std::string outcome;         ///< "success", "failure" or "aborted"
  std::string reason;          ///< why, in a word or two ("takeover", "estop", "operator")
  std::string note;            ///< free text given at the end
  bool discarded = false;      ///< what it taught was undone; retraining skips its samples
  std::uint32_t units_end = 0;  ///< network size after it (after the undo, when discarded)
};

/// Counters, all monotonic since open; readable from any thread.
struct StoreStats {
  std::uint64_t offered = 0;         ///< samples accepted by offer()
  std::uint64_t committed = 0;       ///< samples in committed transactions
  std::uint64_t dropped_full = 0;    ///< offer() refused: ring full (overflow)
  std::uint64_t dropped_no_session = 0;  ///< offer() refused: no session open
  std::uint64_t write_failed = 0;    ///< samples lost with a failed transaction
  std::uint64_t events_dropped = 0;  ///< log_event() refused: command queue full
  std::uint64_t commits = 0;         ///< transactions committed
  std::uint64_t failed_commits = 0;  ///< batches given up (lost) after their last attempt
  std::uint64_t batch_retries = 0;   ///< replays of batches that had failed on a lock
  std::uint64_t frames_offered = 0;  ///< camera frames accepted by offer_frame()
  std::uint64_t frames_committed = 0;  ///< camera frames in committed transactions
  std::uint64_t frames_dropped = 0;  ///< offer_frame() refused: frame queue full
  std::uint64_t frame_bytes = 0;     ///< JPEG bytes of the frames in the file and accepted since
  bool frame_budget_reached = false; ///< a frame was refused for the budget: no more are recorded
  std::optional<std::uint64_t> last_committed_tick;  ///< tick of the newest committed sample
  bool writing_ok = true;            ///< false while the last transaction failed
};

class Store final : public SampleSink {
 public:
  /// Opens or creates the database at `path`: WAL, synchronous=NORMAL,
  /// schema created or migrated to the current version, writer started.
  /// Errors name the file: db_locked, db_readonly, db_full, db_corrupt,
  /// db_cantopen, db_version, db_io, db_error.
  static common::Result<std::unique_ptr<Store>> open(const std::string& path, StoreOptions options = {});

  /// Ends an open session (at the last sample's time), commits everything
  /// queued and stops the writer.
  ~Store() override;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  Store(Store&&) = delete;
  Store& operator=(Store&&) = delete;

  /// Starts recording a new session (ending the open one, if any, at
  /// info.start_t). Returns its id at once; the row is written by the writer.
  common::Result<SessionId> start_session(SessionStart info);
  /// Ends the open session at `end_t` [ns control clock]; fails when none is open.
  common::Result<void> end_session(common::Duration end_t);
  /// The session samples are recorded into, if one is open.
  [[nodiscard]] std::optional<SessionId> current_session() const noexcept;

  /// Queues one sample for the open session. Never blocks, never allocates;
  /// false (and counted) when the ring is full or no session is open.
  /// Single producer: call it from one thread (the control loop) only.
  [[nodiscard]] bool offer(const Sample& sample) noexcept override;

  /// Queues one camera frame for the open session (any thread; takes the
  /// short mutex, never waits for the writer). Once a frame would pass
  /// StoreOptions::frame_budget_bytes, it and every later one are refused
  /// with FrameOffer::budget: recording frames stops, samples and events go on.
  FrameOffer offer_frame(std::shared_ptr<const FrameRecord> frame) noexcept;

  /// Queues an event (stamped with the open session, if any). Takes a short
  /// mutex, may allocate: fine from the io thread, sparingly from the control
  /// loop (mode changes, emergency stops). False (counted) when the queue is full.
  bool log_event(Event event) noexcept;

  /// Queues an episode's row (stamped with the open session, if any);
  /// returns its id at once. Samples offered with this id belong to it.
  common::Result<EpisodeId> begin_episode(EpisodeStart episode);
  /// Queues the end of an episode begun here.
  common::Result<void> end_episode(EpisodeId id, EpisodeEnd end);

  /// Queues a model snapshot; returns its id at once.
  common::Result<ModelId> save_model(ModelRecord model);

  /// Waits until everything queued before the call is committed (or failed);
  /// returns the write error if the last transaction failed, or "store_timeout".
  common::Result<void> flush(std::chrono::milliseconds timeout = std::chrono::seconds(10));

  /// Counters and health; cheap, any thread.
  [[nodiscard]] StoreStats stats() const noexcept;
  /// The most recent write failure (kept after recovery, for the log).
  [[nodiscard]] std::optional<common::Error> last_error() const;
  /// The database file.
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  struct Slot {
    SessionId session = 0;
    Sample sample;
  };
  // One queued write other than a sample (a plain struct: commands are rare,
  // and it avoids GCC 12's false maybe-uninitialized on std::variant).
  struct Command {
    enum class Kind : std::uint8_t { begin_session, end_session, event, model, begin_episode, end_episode, frame } kind = Kind::event;
    std::int64_t id = 0;                 // session (begin/end) or model id
    std::string utc;                     // wall-clock stamp of the call
    common::Duration t{0};               // end time (end_session)
    SessionStart session;                // begin_session
    std::optional<SessionId> event_session;  // event: the session open at the call
    Event event;                         // event
    ModelRecord model;                   // model
    EpisodeStart episode_start;          // begin_episode (id = episode, event_session = its session)
    EpisodeEnd episode_end;              // end_episode (id = episode)
    std::shared_ptr<const FrameRecord> frame;  // frame (id = session, t = its sequence number in the session)
  };
  struct Statements;

  Store(std::string path, StoreOptions options, sql::Connection db);
  bool enqueue(Command command);
  /// Queues one command; the caller holds mutex_ and has checked the capacity.
  void push_locked(Command command);
  static Command end_session_command(SessionId id, common::Duration end_t);
  void run() noexcept;
  /// Records a "store_overflow" event into the batch; a write error goes to `batch_error`.
  void report_overflow(std::optional<common::Error>& batch_error);
  common::Result<void> execute(const Command& command);
  common::Result<void> insert_sample(const Slot& slot);
  common::Result<void> begin();
  /// COMMIT; on failure the transaction may still be open (rollback() ends it).
  common::Result<void> commit();
  /// Ends an open transaction without writing it.
  void rollback() noexcept;
  /// Writes the batch's modes_seen for `session` (after a replay).
  common::Result<void> write_modes(SessionId session);
  /// Replays the writer's copy of the batch (commands, samples, modes) in a
  /// fresh transaction and commits it.
  common::Result<void> replay_batch();
  /// Retries a batch that failed with `error` while the error is a lock and
  /// attempts remain. Returns the attempt (> 0) whose replay committed, or
  /// minus the number of failed replays (<= 0); then `error` is the last one.
  int retry_batch(common::Error& error);
  /// Counts a batch as lost after `retries` replays and keeps its error for
  /// stats()/last_error().
  void fail_transaction(common::Error error, int retries);

  const std::string path_;
  const StoreOptions options_;
  sql::Connection db_;
  std::unique_ptr<Statements> stmts_;

  // Ring (single producer: offer(); single consumer: the writer).
  std::vector<Slot> ring_;
  std::size_t mask_ = 0;
  alignas(64) std::atomic<std::uint64_t> head_{0};  // next slot to fill (producer)
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // next slot to drain (consumer)
  std::atomic<SessionId> session_{0};               // 0 = none open
  std::atomic<std::int64_t> last_sample_t_ns_{0};

  // Counters.
  std::atomic<std::uint64_t> dropped_full_{0}, dropped_no_session_{0}, committed_{0}, write_failed_{0},
      events_dropped_{0}, commits_{0}, failed_commits_{0}, batch_retries_{0}, done_{0};
  std::atomic<std::int64_t> last_committed_tick_{-1};
  std::atomic<bool> writing_ok_{true};
  std::atomic<std::uint64_t> frames_offered_{0}, frames_committed_{0}, frames_dropped_{0}, frame_bytes_{0};
  std::atomic<bool> frame_budget_reached_{false};

  // Commands, flush and stop (the writer holds mutex_ only to swap queues).
  mutable std::mutex mutex_;
  std::condition_variable cv_;       // writer wakes: commands, flush, stop
  std::condition_variable done_cv_;  // flush() wakes: progress
  std::vector<Command> commands_;
  std::uint64_t commands_queued_ = 0, commands_done_ = 0;
  bool flush_requested_ = false, stop_ = false;
  std::optional<common::Error> last_error_;
  SessionId next_session_id_ = 1;
  ModelId next_model_id_ = 1;
  EpisodeId next_episode_id_ = 1;
  std::int64_t next_frame_seq_ = 1;   // per session, from 1 (reset by start_session)
  std::size_t frames_queued_ = 0;     // frame commands in commands_

  // Writer-thread state.
  bool in_txn_ = false;
  std::chrono::steady_clock::time_point txn_started_{};
  std::uint64_t reported_overflow_ = 0;
  std::chrono::steady_clock::time_point overflow_reported_at_{};
  /// Modes seen per session, in order of first appearance. Per session, not
  /// "the current one": the writer drains the sample ring and the command
  /// queue separately, so samples of a session may come before its begin
  /// command or after the next session's.
  std::map<SessionId, std::vector<std::string>> modes_seen_;
  // The open batch, copied so that a batch rolled back on a lock can be
  // replayed: the ring slots are handed back to the producer as they are
  // drained, and the commands are moved out of the queue.
  std::vector<Slot> batch_samples_;
  std::vector<Command> batch_commands_;
  std::vector<SessionId> batch_new_modes_;  // sessions whose modes_seen changed in the batch

  std::thread writer_;  // last: started after everything above exists
};

/// Current wall-clock time as ISO 8601 UTC with milliseconds ("2026-12-13T06:15:00.123Z").
[[nodiscard]] std::string utc_now_iso();

}  // namespace store
