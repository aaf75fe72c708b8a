#include "store/reader.hpp"

#include <algorithm>
#include <iterator>

#include <nlohmann/json.hpp>

#include "store/codec.hpp"
#include "store/schema.hpp"

namespace store {

namespace {

std::optional<std::int64_t> opt_int(sqlite3_stmt* s, int col) {
  if (sqlite3_column_type(s, col) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_int64(s, col);
}

// Session and model lists are JSON arrays written by the Store; a damaged
// one is reported as empty rather than failing a whole listing.
template <class T>
std::vector<T> json_list(const std::string& text) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  std::vector<T> out;
  if (!j.is_array()) return out;
  for (const auto& v : j) {
    if constexpr (std::is_same_v<T, std::string>) {
      if (v.is_string()) out.push_back(v.get<std::string>());
    } else {
      if (v.is_number_integer()) out.push_back(v.get<T>());
    }
  }
  return out;
}

// A lookup by id: its one row, or `missing_code` when there is none.
template <class Row>
common::Result<Row> first_row(common::Result<std::vector<Row>> rows, const char* missing_code, std::string missing) {
  if (!rows) return std::move(rows).error();
  if (rows->empty()) return common::fail(missing_code, std::move(missing));
  return std::move(rows->front());
}

}  // namespace

common::Result<bool> SampleCursor::next(Sample& out) {
  const int rc = sqlite3_step(stmt_.get());
  if (rc == SQLITE_DONE) return false;
  if (rc != SQLITE_ROW) return db_->error(rc, "cannot read samples");
  if (auto r = codec::read_sample(stmt_.get(), 0, out); !r) {
    return common::fail(r.error().code, db_->path() + ": " + r.error().message);
  }
  return true;
}

common::Result<Reader> Reader::open(const std::string& path, int busy_timeout_ms) {
  auto db = sql::Connection::open(path, sql::OpenMode::read_only, busy_timeout_ms);
  if (!db) return std::move(db).error();
  auto version = schema::check_readable(*db);
  if (!version) return std::move(version).error();
  return Reader(std::make_shared<sql::Connection>(std::move(db).value()), *version);
}

common::Result<std::vector<SessionInfo>> Reader::query_sessions(const std::string& tail,
                                                                const std::vector<std::int64_t>& binds) {
  const std::string v2_cols = version_ >= 2 ? "s.learner_json, s.initial_model_id" : "'{}', NULL";
  const std::string text =
      "SELECT s.id, s.start_utc, s.end_utc, s.start_t_ns, s.end_t_ns, s.operator, s.note, s.modes_seen,"
      " s.robot_json, s.world_json, " + v2_cols +
      ", (SELECT count(*) FROM samples WHERE session_id = s.id),"
      " (SELECT count(*) FROM samples WHERE session_id = s.id AND learning = 1),"
      " (SELECT min(tick) FROM samples WHERE session_id = s.id),"
      " (SELECT max(tick) FROM samples WHERE session_id = s.id),"
      " (SELECT t_ns FROM samples WHERE session_id = s.id ORDER BY tick ASC LIMIT 1),"
      " (SELECT t_ns FROM samples WHERE session_id = s.id ORDER BY tick DESC LIMIT 1)"
      " FROM sessions s " + tail;
  auto stmt = db_->prepare(text);
  if (!stmt) return std::move(stmt).error();
  sqlite3_stmt* s = stmt->get();
  for (std::size_t i = 0; i < binds.size(); ++i) sqlite3_bind_int64(s, static_cast<int>(i + 1), binds[i]);
  std::vector<SessionInfo> out;
  int rc = 0;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    SessionInfo info;
    info.id = sqlite3_column_int64(s, 0);
    info.start_utc = sql::column_text(s, 1);
    if (sqlite3_column_type(s, 2) != SQLITE_NULL) info.end_utc = sql::column_text(s, 2);
    info.start_t = common::Duration(sqlite3_column_int64(s, 3));
    if (auto e = opt_int(s, 4)) info.end_t = common::Duration(*e);
    info.operator_name = sql::column_text(s, 5);
    info.note = sql::column_text(s, 6);
    info.modes_seen = json_list<std::string>(sql::column_text(s, 7));
    info.robot_json = sql::column_text(s, 8);
    info.world_json = sql::column_text(s, 9);
    info.learner_json = sql::column_text(s, 10);
    info.initial_model_id = opt_int(s, 11);
    info.sample_count = static_cast<std::uint64_t>(sqlite3_column_int64(s, 12));
    info.learning_samples = static_cast<std::uint64_t>(sqlite3_column_int64(s, 13));
    if (auto t = opt_int(s, 14)) info.first_tick = static_cast<std::uint64_t>(*t);
    if (auto t = opt_int(s, 15)) info.last_tick = static_cast<std::uint64_t>(*t);
    if (auto t = opt_int(s, 16)) info.first_t = common::Duration(*t);
    if (auto t = opt_int(s, 17)) info.last_t = common::Duration(*t);
    out.push_back(std::move(info));
  }
  if (rc != SQLITE_DONE) return db_->error(rc, "cannot list sessions");
  return out;
}

common::Result<std::vector<SessionInfo>> Reader::sessions() { return query_sessions("ORDER BY s.id", {}); }

common::Result<Reader::SessionPage> Reader::sessions_page(std::optional<SessionId> before, std::size_t limit) {
  // Newest first with one row more than asked, so the extra row says
  // whether older sessions remain without a second count query.
  const auto want = static_cast<std::int64_t>(std::min<std::size_t>(limit, 1u << 30)) + 1;
  auto rows = before ? query_sessions("WHERE s.id < ? ORDER BY s.id DESC LIMIT ?", {*before, want})
                     : query_sessions("ORDER BY s.id DESC LIMIT ?", {want});
  if (!rows) return std::move(rows).error();
  SessionPage page;
  page.more = rows->size() > limit;
  if (page.more) rows->pop_back();
  page.sessions.assign(std::make_move_iterator(rows->rbegin()), std::make_move_iterator(rows->rend()));
  return page;
}

common::Result<SessionInfo> Reader::session(SessionId id) {
  return first_row(query_sessions("WHERE s.id = ? ORDER BY s.id", {id}), "no_session", path() + ": no session " + std::to_string(id));
}

common::Result<SampleCursor> Reader::samples(SessionId id, bool learning_only) {
  const std::string text = "SELECT " + codec::sample_columns(version_) +
                           " FROM samples WHERE session_id = ?" + (learning_only ? " AND learning = 1" : "") +
                           // What was learned in a discarded episode was undone online (the
                           // network went back to the episode's start), so it is not learned here.
                           (learning_only && version_ >= 4
                                ? " AND (episode_id IS NULL OR episode_id NOT IN (SELECT id FROM episodes WHERE discarded = 1))"
                                : "") +
                           " ORDER BY tick";
  auto stmt = db_->prepare(text);
  if (!stmt) return std::move(stmt).error();
  sqlite3_bind_int64(stmt->get(), 1, id);
  return SampleCursor(db_, std::move(stmt).value());
}

namespace {

constexpr const char* kFrameColumns =
    "SELECT seq, tick, capture_t_ns, width, height, format, fx_px, fy_px, cx_px, cy_px, data FROM camera_frames ";

FrameRow read_frame(sqlite3_stmt* s) {
  FrameRow row;
  row.seq = sqlite3_column_int64(s, 0);
  FrameRecord& f = row.frame;
  f.tick = opt_int(s, 1);
  f.capture_t = common::Duration(sqlite3_column_int64(s, 2));
  f.width = static_cast<std::uint32_t>(sqlite3_column_int64(s, 3));
  f.height = static_cast<std::uint32_t>(sqlite3_column_int64(s, 4));
  f.format = sql::column_text(s, 5);
  if (sqlite3_column_type(s, 6) != SQLITE_NULL) {
    f.intrinsics = std::array<double, 4>{sqlite3_column_double(s, 6), sqlite3_column_double(s, 7),
                                         sqlite3_column_double(s, 8), sqlite3_column_double(s, 9)};
  }
  const void* blob = sqlite3_column_blob(s, 10);
  const int n = sqlite3_column_bytes(s, 10);
  if (blob != nullptr && n > 0) f.data.assign(static_cast<const char*>(blob), static_cast<std::size_t>(n));
  return row;
}

}  // namespace

common::Result<std::vector<FrameRow>> Reader::frames(SessionId id) {
  std::vector<FrameRow> out;
  if (version_ < 6) return out;
  auto stmt = db_->prepare(std::string(kFrameColumns) + "WHERE session_id = ? ORDER BY capture_t_ns, seq");
  if (!stmt) return std::move(stmt).error();
  sqlite3_bind_int64(stmt->get(), 1, id);
  int rc = 0;
  while ((rc = sqlite3_step(stmt->get())) == SQLITE_ROW) out.push_back(read_frame(stmt->get()));
  if (rc != SQLITE_DONE) return db_->error(rc, "cannot read camera frames");
  return out;
}

common::Result<std::optional<FrameRow>> Reader::newest_frame(SessionId id, common::Duration after, common::Duration upto) {
  if (version_ < 6) return std::optional<FrameRow>{};
  auto stmt = db_->prepare(std::string(kFrameColumns) +
                           "WHERE session_id = ? AND capture_t_ns > ? AND capture_t_ns <= ?"
                           " ORDER BY capture_t_ns DESC, seq DESC LIMIT 1");
  if (!stmt) return std::move(stmt).error();
  sqlite3_bind_int64(stmt->get(), 1, id);
  sqlite3_bind_int64(stmt->get(), 2, after.count());
  sqlite3_bind_int64(stmt->get(), 3, upto.count());
  const int rc = sqlite3_step(stmt->get());
  if (rc == SQLITE_DONE) return std::optional<FrameRow>{};
  if (rc != SQLITE_ROW) return db_->error(rc, "cannot read a camera frame");
  return std::optional<FrameRow>{read_frame(stmt->get())};
}

common::Result<std::vector<EventRow>> Reader::events(SessionId id) {
  auto stmt = db_->prepare(
      "SELECT id, session_id, t_ns, tick, kind, detail FROM events WHERE session_id = ? ORDER BY t_ns, id");
  if (!stmt) return std::move(stmt).error();
  sqlite3_stmt* s = stmt->get();
  sqlite3_bind_int64(s, 1, id);
  std::vector<EventRow> out;
  int rc = 0;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    EventRow e;
    e.id = sqlite3_column_int64(s, 0);
    e.session_id = opt_int(s, 1);
    e.t = common::Duration(sqlite3_column_int64(s, 2));
    if (auto t = opt_int(s, 3)) e.tick = static_cast<std::uint64_t>(*t);
    e.kind = sql::column_text(s, 4);
    e.detail_json = sql::column_text(s, 5);
    out.push_back(std::move(e));
  }
  if (rc != SQLITE_DONE) return db_->error(rc, "cannot read events");
  return out;
}

common::Result<std::vector<EpisodeRow>> Reader::episodes(SessionId id) {
  std::vector<EpisodeRow> out;
  if (version_ < 4) return out;
  auto stmt = db_->prepare(
      "SELECT id, session_id, kind, parent_id, operator, start_utc, end_utc, start_tick, end_tick, start_t_ns, end_t_ns,"
      " start_x_m, start_y_m, start_heading_rad, units_start, units_end, outcome, reason, note, discarded"
      " FROM episodes WHERE session_id = ? ORDER BY start_tick, id");
  if (!stmt) return std::move(stmt).error();
  sqlite3_stmt* s = stmt->get();
  sqlite3_bind_int64(s, 1, id);
  int rc = 0;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    EpisodeRow e;
    e.id = sqlite3_column_int64(s, 0);
    e.session_id = opt_int(s, 1);
    e.kind = sql::column_text(s, 2);
    e.parent_id = opt_int(s, 3);
    e.operator_name = sql::column_text(s, 4);
    e.start_utc = sql::column_text(s, 5);
    if (sqlite3_column_type(s, 6) != SQLITE_NULL) e.end_utc = sql::column_text(s, 6);
    e.start_tick = static_cast<std::uint64_t>(sqlite3_column_int64(s, 7));
    if (auto t = opt_int(s, 8)) e.end_tick = static_cast<std::uint64_t>(*t);
    e.start_t = common::Duration(sqlite3_column_int64(s, 9));
    if (auto t = opt_int(s, 10)) e.end_t = common::Duration(*t);
    if (sqlite3_column_type(s, 11) != SQLITE_NULL) {
      e.start_pose = hal::Pose2D{sqlite3_column_double(s, 11), sqlite3_column_double(s, 12),
                                 sqlite3_column_double(s, 13)};
    }
    e.units_start = static_cast<std::uint32_t>(sqlite3_column_int64(s, 14));
    if (auto u = opt_int(s, 15)) e.units_end = static_cast<std::uint32_t>(*u);
    if (sqlite3_column_type(s, 16) != SQLITE_NULL) e.outcome = sql::column_text(s, 16);
    e.reason = sql::column_text(s, 17);
    e.note = sql::column_text(s, 18);
    e.discarded = sqlite3_column_int(s, 19) != 0;
    out.push_back(std::move(e));
  }
  if (rc != SQLITE_DONE) return db_->error(rc, "cannot read episodes");
  return out;
}

common::Result<std::vector<ModelInfo>> Reader::query_models(const std::string& where, std::int64_t id) {
  std::vector<ModelInfo> out;
  if (version_ < 2) return out;
  auto stmt = db_->prepare("SELECT id, created_utc, name, session_id, trained_on, units, model_json FROM models " +
                           where + " ORDER BY id");
  if (!stmt) return std::move(stmt).error();
  sqlite3_stmt* s = stmt->get();
  if (!where.empty()) sqlite3_bind_int64(s, 1, id);
  int rc = 0;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    ModelInfo m;
    m.id = sqlite3_column_int64(s, 0);
    m.created_utc = sql::column_text(s, 1);
    m.name = sql::column_text(s, 2);
    m.session_id = opt_int(s, 3);
    m.trained_on = json_list<SessionId>(sql::column_text(s, 4));
    m.units = static_cast<std::uint32_t>(sqlite3_column_int64(s, 5));
    m.model_json = sql::column_text(s, 6);
    out.push_back(std::move(m));
  }
  if (rc != SQLITE_DONE) return db_->error(rc, "cannot read models");
  return out;
}

common::Result<std::vector<ModelInfo>> Reader::models() { return query_models("", 0); }

common::Result<ModelInfo> Reader::model(ModelId id) {
  return first_row(query_models("WHERE id = ?", id), "no_model", path() + ": no model " + std::to_string(id));
}

common::Result<std::vector<std::string>> Reader::integrity_check() {
  auto stmt = db_->prepare("PRAGMA integrity_check");
  if (!stmt) return std::move(stmt).error();
  std::vector<std::string> findings;
  int rc = 0;
  while ((rc = sqlite3_step(stmt->get())) == SQLITE_ROW) {
    std::string line = sql::column_text(stmt->get(), 0);
    if (line != "ok") findings.push_back(std::move(line));
  }
  if (rc != SQLITE_DONE) return db_->error(rc, "integrity check failed to run");
  return findings;
}

}  // namespace store
