#pragma once
// Reading the sensory-motor database: sessions, samples in tick order,
// events, models, and an integrity check. A Reader opens the file read-only,
// so it can run beside a live Store (WAL readers never block the writer) and
// on files the process may not write. Readers accept schema versions 1..2.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "store/sample.hpp"
#include "store/sqlite.hpp"
#include "store/store.hpp"

namespace store {

/// One row of the sessions table plus sample statistics.
struct SessionInfo {
  SessionId id = 0;
  std::string start_utc;                 ///< ISO 8601 UTC wall clock
  std::optional<std::string> end_utc;    ///< none: still open, or the process died
  common::Duration start_t{0};           ///< [ns] control clock
  std::optional<common::Duration> end_t; ///< [ns] control clock
  std::string operator_name;
  std::string note;
  std::vector<std::string> modes_seen;   ///< in order of first appearance
  std::string robot_json;
  std::string world_json;
  std::string learner_json;              ///< "{}" in a version-1 file
  std::optional<ModelId> initial_model_id;
  std::uint64_t sample_count = 0;
  std::uint64_t learning_samples = 0;    ///< samples with learning = 1
  std::optional<std::uint64_t> first_tick, last_tick;
  std::optional<common::Duration> first_t, last_t;  ///< [ns] of the first and last sample
};

/// One row of the events table.
struct EventRow {
  std::int64_t id = 0;
  std::optional<SessionId> session_id;
  common::Duration t{0};
  std::optional<std::uint64_t> tick;
  std::string kind;
  std::string detail_json;
};

/// One row of the episodes table (schema 4; SCHEMA.md).
struct EpisodeRow {
  EpisodeId id = 0;
  std::optional<SessionId> session_id;
  std::string kind;                    ///< demonstration, trial, correction, reset
  std::optional<EpisodeId> parent_id;  ///< correction: the trial it took over
  std::string operator_name;
  std::string start_utc;
  std::optional<std::string> end_utc;  ///< absent while open (or the recorder died)
  std::uint64_t start_tick = 0;
  std::optional<std::uint64_t> end_tick;
  common::Duration start_t{0};         ///< [ns] control clock
  std::optional<common::Duration> end_t;
  std::optional<hal::Pose2D> start_pose;  ///< odometry at the start
  std::uint32_t units_start = 0;
  std::optional<std::uint32_t> units_end;
  std::string outcome;                 ///< success, failure, aborted; '' while open
  std::string reason;
  std::string note;
  bool discarded = false;
};

/// One row of the camera_frames table (schema 6; SCHEMA.md).
struct FrameRow {
  std::int64_t seq = 0;               ///< 1, 2, ... within the session
  FrameRecord frame;                  ///< tick, capture time, size, format, pinhole, bytes
};

/// One row of the models table.
struct ModelInfo {
  ModelId id = 0;
  std::string created_utc;
  std::string name;
  std::optional<SessionId> session_id;
  std::vector<SessionId> trained_on;
  std::uint32_t units = 0;
  std::string model_json;
};

/// Iterates the samples of one session in tick order. Keeps its connection
/// alive on its own, so it may outlive the Reader that made it.
class SampleCursor {
 public:
  /// Fills `out` with the next sample; false at the end.
  common::Result<bool> next(Sample& out);
  /// Calls `visit(const Sample&)` for every remaining sample in order. Stops
  /// at the first read error, or at the first error `visit` returns when it
  /// returns a common::Result<void>.
  template <class Visit>
  common::Result<void> for_each(Visit&& visit) {
    Sample s;
    for (;;) {
      auto more = next(s);
      if (!more) return std::move(more).error();
      if (!*more) return {};
      if constexpr (std::is_void_v<std::invoke_result_t<Visit&, const Sample&>>) {
        visit(static_cast<const Sample&>(s));
      } else {
        if (auto r = visit(static_cast<const Sample&>(s)); !r) return r;
      }
    }
  }

 private:
  friend class Reader;
  SampleCursor(std::shared_ptr<sql::Connection> db, sql::StmtHandle stmt)
      : db_(std::move(db)), stmt_(std::move(stmt)) {}
  std::shared_ptr<sql::Connection> db_;
  sql::StmtHandle stmt_;
};

class Reader {
 public:
  /// Opens `path` read-only; fails (naming the file) when it is missing,
  /// not a database, or of an unknown schema version.
  static common::Result<Reader> open(const std::string& path, int busy_timeout_ms = 1000);

  /// All sessions, oldest first.
  common::Result<std::vector<SessionInfo>> sessions();
  /// One page of sessions: the `limit` newest with an id below `before`
  /// (all ids when unset), oldest first. `more` tells whether older ones
  /// remain, so a caller pages back with before = the page's first id.
  struct SessionPage {
    std::vector<SessionInfo> sessions;
    bool more = false;
  };
  common::Result<SessionPage> sessions_page(std::optional<SessionId> before, std::size_t limit);
  /// One session; "no_session" when there is none with that id.
  common::Result<SessionInfo> session(SessionId id);
  /// The samples of a session in tick order (only learning = 1 ones when asked).
  common::Result<SampleCursor> samples(SessionId id, bool learning_only = false);
  /// The episodes of a session, oldest first (none in files older than schema 4).
  common::Result<std::vector<EpisodeRow>> episodes(SessionId id);
  /// The camera frames of a session in capture order (none before schema 6).
  common::Result<std::vector<FrameRow>> frames(SessionId id);
  /// The newest frame of a session captured in (after, upto] [ns control
  /// clock], if any: what a replay shows once its clock reaches `upto`.
  common::Result<std::optional<FrameRow>> newest_frame(SessionId id, common::Duration after, common::Duration upto);
  /// The events of a session in time order.
  common::Result<std::vector<EventRow>> events(SessionId id);
  /// All models (with their JSON), oldest first; empty for a version-1 file.
  common::Result<std::vector<ModelInfo>> models();
  /// One model; "no_model" when there is none with that id.
  common::Result<ModelInfo> model(ModelId id);
  /// PRAGMA integrity_check: empty when the file is sound, else its findings.
  common::Result<std::vector<std::string>> integrity_check();
  /// The file's schema version (PRAGMA user_version).
  [[nodiscard]] int schema_version() const noexcept { return version_; }
  /// The database file.
  [[nodiscard]] const std::string& path() const noexcept { return db_->path(); }

 private:
  Reader(std::shared_ptr<sql::Connection> db, int version) : db_(std::move(db)), version_(version) {}
  /// `tail` is the WHERE/ORDER BY/LIMIT part, `binds` its ? parameters in order.
  common::Result<std::vector<SessionInfo>> query_sessions(const std::string& tail, const std::vector<std::int64_t>& binds);
  common::Result<std::vector<ModelInfo>> query_models(const std::string& where, std::int64_t id);
  std::shared_ptr<sql::Connection> db_;
  int version_;
};

}  // namespace store
