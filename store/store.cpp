// Store: the writer thread and everything it owns (sample ring, command
// queue, transactions, health). Over 500 lines because the ring, the queue
// and the transaction loop share one lock discipline and one set of
// invariants (store.hpp); split, each piece would expose the others' state.

#include "store/store.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <thread>
#include <nlohmann/json.hpp>

#include "store/codec.hpp"
#include "store/schema.hpp"

namespace store {

namespace {

std::size_t round_up_pow2(std::size_t n) {
  std::size_t p = 1;
  while (p < n) p <<= 1;
  return p;
}

std::string ids_json(const std::vector<SessionId>& ids) {
  nlohmann::json a = nlohmann::json::array();
  for (SessionId id : ids) a.push_back(id);
  return a.dump();
}

}  // namespace

std::string utc_now_iso() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t secs = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms));
  return buf;
}

// Prepared once at open, reused for every row (writer thread only after open).
struct Store::Statements {
  sql::StmtHandle insert_sample, insert_session, end_session, update_modes, insert_event, insert_model, insert_episode,
      end_episode, insert_frame;
};

common::Result<std::unique_ptr<Store>> Store::open(const std::string& path, StoreOptions options) {
  auto db = sql::Connection::open(path, sql::OpenMode::read_write_create, options.busy_timeout_ms);
  if (!db) return std::move(db).error();
  if (auto r = schema::configure_writer(*db); !r) return std::move(r).error();
  if (options.max_page_count > 0) {
    auto r = db->query_int("PRAGMA max_page_count = " + std::to_string(options.max_page_count));
    if (!r) return std::move(r).error();
  }
  if (auto v = schema::create_or_migrate(*db); !v) {
    return std::move(v).error();
  } else if (*v != 0 && *v != schema::kCurrentVersion) {
    spdlog::info("store: migrated {} from schema version {} to {}", path, *v, schema::kCurrentVersion);
  }
  auto max_session = db->query_int("SELECT coalesce(max(id), 0) FROM sessions");
  if (!max_session) return std::move(max_session).error();
  auto max_model = db->query_int("SELECT coalesce(max(id), 0) FROM models");
  if (!max_model) return std::move(max_model).error();
  auto max_episode = db->query_int("SELECT coalesce(max(id), 0) FROM episodes");
  if (!max_episode) return std::move(max_episode).error();

  auto frame_bytes = db->query_int("SELECT coalesce(sum(length(data)), 0) FROM camera_frames");
  if (!frame_bytes) return std::move(frame_bytes).error();

  auto stmts = std::make_unique<Statements>();
  struct Prep {
    sql::StmtHandle* into;
    const char* text;
  };
  const Prep preps[] = {
      {&stmts->insert_sample, schema::kInsertSampleSql},
      {&stmts->insert_session,
       "INSERT INTO sessions (id, start_utc, start_t_ns, operator, note, robot_json, world_json, learner_json,"
       " initial_model_id) VALUES (?,?,?,?,?,?,?,?,?)"},
      {&stmts->end_session, "UPDATE sessions SET end_utc = ?, end_t_ns = ? WHERE id = ?"},
      {&stmts->update_modes, "UPDATE sessions SET modes_seen = ? WHERE id = ?"},
      {&stmts->insert_event, "INSERT INTO events (session_id, t_ns, tick, kind, detail) VALUES (?,?,?,?,?)"},
      {&stmts->insert_model,
       "INSERT INTO models (id, created_utc, name, session_id, trained_on, units, model_json)"
       " VALUES (?,?,?,?,?,?,?)"},
      {&stmts->insert_episode,
       "INSERT INTO episodes (id, session_id, kind, parent_id, operator, start_utc, start_tick, start_t_ns, start_x_m,"
       " start_y_m, start_heading_rad, units_start, note) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?)"},
      {&stmts->insert_frame, schema::kInsertFrameSql},
      {&stmts->end_episode,
       "UPDATE episodes SET end_utc = ?, end_tick = ?, end_t_ns = ?, outcome = ?, reason = ?,"
       " note = CASE WHEN ? = '' THEN note WHEN note = '' THEN ? ELSE note || '; ' || ? END,"
       " discarded = ?, units_end = ? WHERE id = ?"},
  };
  for (const Prep& p : preps) {
    auto s = db->prepare(p.text);
    if (!s) return std::move(s).error();
    *p.into = std::move(s).value();
  }
  std::unique_ptr<Store> store(new Store(path, options, std::move(db).value()));
  store->stmts_ = std::move(stmts);
  store->next_session_id_ = *max_session + 1;
  store->next_model_id_ = *max_model + 1;
  store->next_episode_id_ = *max_episode + 1;
  store->frame_bytes_.store(static_cast<std::uint64_t>(*frame_bytes));
  store->writer_ = std::thread([s = store.get()] { s->run(); });
  return store;
}

Store::Store(std::string path, StoreOptions options, sql::Connection db)
    : path_(std::move(path)), options_(options), db_(std::move(db)) {
  const std::size_t cap = round_up_pow2(std::max<std::size_t>(options_.queue_capacity, 2));
  ring_.resize(cap);
  mask_ = cap - 1;
  // Reserved once, so the writer does not allocate per sample in steady state.
  batch_samples_.reserve(std::min(options_.max_batch_samples, cap));
}

Store::~Store() {
  if (auto open = current_session()) {
    const std::int64_t last_t = last_sample_t_ns_.load(std::memory_order_relaxed);
    (void)end_session(common::Duration(last_t));
  }
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (writer_.joinable()) writer_.join();
  stmts_.reset();  // finalize before the connection closes
}

bool Store::enqueue(Command command) {
  {
    std::lock_guard lock(mutex_);
    if (commands_.size() >= options_.event_queue_capacity) return false;
    push_locked(std::move(command));
  }
  cv_.notify_one();
  return true;
}

void Store::push_locked(Command command) {
  commands_.push_back(std::move(command));
  ++commands_queued_;  // flush() waits until the writer has executed this many
}

Store::Command Store::end_session_command(SessionId id, common::Duration end_t) {
  Command end;
  end.kind = Command::Kind::end_session;
  end.id = id;
  end.t = end_t;
  end.utc = utc_now_iso();
  return end;
}

common::Result<SessionId> Store::start_session(SessionStart info) {
  SessionId id = 0;
  {
    std::lock_guard lock(mutex_);
    if (commands_.size() + 2 > options_.event_queue_capacity) {
      return common::fail("store_busy", path_ + ": command queue full, session not started");
    }
    id = next_session_id_++;
    next_frame_seq_ = 1;
    const SessionId previous = session_.load(std::memory_order_relaxed);
    if (previous != 0) push_locked(end_session_command(previous, info.start_t));
    Command begin;
    begin.kind = Command::Kind::begin_session;
    begin.id = id;
    begin.utc = utc_now_iso();
    begin.session = std::move(info);
    push_locked(std::move(begin));
    // Published under the lock so a session's begin is always queued before
    // any sample stamped with its id can be drained.
    session_.store(id, std::memory_order_release);
  }
  cv_.notify_one();
  return id;
}

common::Result<void> Store::end_session(common::Duration end_t) {
  {
    std::lock_guard lock(mutex_);
    const SessionId id = session_.load(std::memory_order_relaxed);
    if (id == 0) return common::fail("no_session", path_ + ": no session is being recorded");
    push_locked(end_session_command(id, end_t));
    session_.store(0, std::memory_order_release);
  }
  cv_.notify_one();
  return {};
}

std::optional<SessionId> Store::current_session() const noexcept {
  const SessionId id = session_.load(std::memory_order_acquire);
  if (id == 0) return std::nullopt;
  return id;
}

bool Store::offer(const Sample& sample) noexcept {
  const SessionId session = session_.load(std::memory_order_acquire);
  if (session == 0) {
    dropped_no_session_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const std::uint64_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) >= ring_.size()) {
    dropped_full_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  Slot& slot = ring_[head & mask_];
  slot.session = session;
  slot.sample = sample;
  last_sample_t_ns_.store(sample.frame.t.count(), std::memory_order_relaxed);
  head_.store(head + 1, std::memory_order_release);
  return true;
}

FrameOffer Store::offer_frame(std::shared_ptr<const FrameRecord> frame) noexcept {
  try {
    {
      std::lock_guard lock(mutex_);
      const SessionId session = session_.load(std::memory_order_relaxed);
      if (session == 0 || !frame) return FrameOffer::no_session;
      if (frame_budget_reached_.load(std::memory_order_relaxed)) return FrameOffer::budget;
      const std::uint64_t bytes = frame_bytes_.load(std::memory_order_relaxed);
      if (options_.frame_budget_bytes > 0 && bytes + frame->data.size() > options_.frame_budget_bytes) {
        // Sticky: a smaller frame later would only leave holes in the recording.
        frame_budget_reached_.store(true, std::memory_order_release);
        spdlog::warn("store: {}: camera frames reached their budget of {} bytes ({} recorded): no more frames are "
                     "recorded in this run; samples and events go on",
                     path_, options_.frame_budget_bytes, bytes);
        return FrameOffer::budget;
      }
      if (frames_queued_ >= options_.frame_queue_capacity || commands_.size() >= options_.event_queue_capacity) {
        frames_dropped_.fetch_add(1, std::memory_order_relaxed);
        return FrameOffer::queue_full;
      }
      Command c;
      c.kind = Command::Kind::frame;
      c.id = session;
      c.t = common::Duration(next_frame_seq_++);
      frame_bytes_.store(bytes + frame->data.size(), std::memory_order_relaxed);
      c.frame = std::move(frame);
      push_locked(std::move(c));
      ++frames_queued_;
    }
    frames_offered_.fetch_add(1, std::memory_order_relaxed);
    cv_.notify_one();
    return FrameOffer::queued;
  } catch (...) {  // bad_alloc: counted like a full queue
    frames_dropped_.fetch_add(1, std::memory_order_relaxed);
    return FrameOffer::queue_full;
  }
}

bool Store::log_event(Event event) noexcept {
  try {
    const SessionId s = session_.load(std::memory_order_acquire);
    std::optional<SessionId> session;
    if (s != 0) session = s;
    Command c;
    c.kind = Command::Kind::event;
    c.event_session = session;
    c.event = std::move(event);
    if (enqueue(std::move(c))) return true;
  } catch (...) {  // bad_alloc: counted like a full queue, never thrown at the caller
  }
  events_dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

common::Result<ModelId> Store::save_model(ModelRecord model) {
  ModelId id = 0;
  {
    std::lock_guard lock(mutex_);
    if (commands_.size() >= options_.event_queue_capacity) {
      return common::fail("store_busy", path_ + ": command queue full, model not saved");
    }
    id = next_model_id_++;
    Command c;
    c.kind = Command::Kind::model;
    c.id = id;
    c.utc = utc_now_iso();
    c.model = std::move(model);
    push_locked(std::move(c));
  }
  cv_.notify_one();
  return id;
}

common::Result<EpisodeId> Store::begin_episode(EpisodeStart episode) {
  EpisodeId id = 0;
  {
    std::lock_guard lock(mutex_);
    if (commands_.size() >= options_.event_queue_capacity) {
      return common::fail("store_busy", path_ + ": command queue full, episode not recorded");
    }
    id = next_episode_id_++;
    Command c;
    c.kind = Command::Kind::begin_episode;
    c.id = id;
    c.utc = utc_now_iso();
    const SessionId s = session_.load(std::memory_order_relaxed);
    if (s != 0) c.event_session = s;
    c.episode_start = std::move(episode);
    push_locked(std::move(c));
  }
  cv_.notify_one();
  return id;
}

common::Result<void> Store::end_episode(EpisodeId id, EpisodeEnd end) {
  Command c;
  c.kind = Command::Kind::end_episode;
  c.id = id;
  c.utc = utc_now_iso();
  c.episode_end = std::move(end);
  if (!enqueue(std::move(c))) return common::fail("store_busy", path_ + ": command queue full, episode end not recorded");
  return {};
}

common::Result<void> Store::flush(std::chrono::milliseconds timeout) {
  const std::uint64_t sample_target = head_.load(std::memory_order_acquire);
  std::unique_lock lock(mutex_);
  const std::uint64_t command_target = commands_queued_;
  flush_requested_ = true;
  cv_.notify_one();
  const bool reached = done_cv_.wait_for(lock, timeout, [&] {
    return (done_.load(std::memory_order_acquire) >= sample_target && commands_done_ >= command_target) || stop_;
  });
  if (!reached) {
    return common::fail("store_timeout", path_ + ": writer did not commit within " +
                                             std::to_string(timeout.count()) + " ms");
  }
  if (!writing_ok_.load(std::memory_order_acquire) && last_error_) return *last_error_;
  return {};
}

StoreStats Store::stats() const noexcept {
  StoreStats s;
  s.offered = head_.load(std::memory_order_acquire);
  s.committed = committed_.load(std::memory_order_acquire);
  s.dropped_full = dropped_full_.load(std::memory_order_relaxed);
  s.dropped_no_session = dropped_no_session_.load(std::memory_order_relaxed);
  s.write_failed = write_failed_.load(std::memory_order_relaxed);
  s.events_dropped = events_dropped_.load(std::memory_order_relaxed);
  s.commits = commits_.load(std::memory_order_relaxed);
  s.failed_commits = failed_commits_.load(std::memory_order_relaxed);
  s.batch_retries = batch_retries_.load(std::memory_order_relaxed);
  const std::int64_t tick = last_committed_tick_.load(std::memory_order_acquire);
  if (tick >= 0) s.last_committed_tick = static_cast<std::uint64_t>(tick);
  s.writing_ok = writing_ok_.load(std::memory_order_acquire);
  s.frames_offered = frames_offered_.load(std::memory_order_relaxed);
  s.frames_committed = frames_committed_.load(std::memory_order_relaxed);
  s.frames_dropped = frames_dropped_.load(std::memory_order_relaxed);
  s.frame_bytes = frame_bytes_.load(std::memory_order_relaxed);
  s.frame_budget_reached = frame_budget_reached_.load(std::memory_order_acquire);
  return s;
}

std::optional<common::Error> Store::last_error() const {
  std::lock_guard lock(mutex_);
  return last_error_;
}

common::Result<void> Store::begin() {
  if (in_txn_) return {};
  if (auto r = db_.exec("BEGIN IMMEDIATE", "cannot begin a transaction"); !r) return r;
  in_txn_ = true;
  txn_started_ = std::chrono::steady_clock::now();
  return {};
}

common::Result<void> Store::execute(const Command& command) {
  if (auto r = begin(); !r) return r;
  sqlite3* db = db_.get();
  auto step = [&](sql::StmtHandle& h, const char* what) -> common::Result<void> {
    const int rc = sqlite3_step(h.get());
    sqlite3_reset(h.get());
    sqlite3_clear_bindings(h.get());
    if (rc != SQLITE_DONE) return sql::make_error(db, path_, rc, what);
    return {};
  };
  switch (command.kind) {
    case Command::Kind::begin_session: {
      const SessionStart& info = command.session;
      sqlite3_stmt* s = stmts_->insert_session.get();
      sqlite3_bind_int64(s, 1, command.id);
      sql::bind_text_static(s, 2, command.utc);
      sqlite3_bind_int64(s, 3, info.start_t.count());
      sql::bind_text_static(s, 4, info.operator_name);
      sql::bind_text_static(s, 5, info.note);
      sql::bind_text_static(s, 6, info.robot_json);
      sql::bind_text_static(s, 7, info.world_json);
      sql::bind_text_static(s, 8, info.learner_json);
      if (info.initial_model_id) {
        sqlite3_bind_int64(s, 9, *info.initial_model_id);
      } else {
        sqlite3_bind_null(s, 9);
      }
      // The writer may have drained this session's first samples before its
      // begin command (the ring and the command queue are separate): keep
      // the modes they showed and write them once the row exists.
      if (auto r = step(stmts_->insert_session, "cannot record the session start"); !r) return r;
      const auto seen = modes_seen_.find(command.id);
      if (seen == modes_seen_.end()) return {};
      const std::string modes = nlohmann::json(seen->second).dump();
      sqlite3_stmt* u = stmts_->update_modes.get();
      sql::bind_text_static(u, 1, modes);
      sqlite3_bind_int64(u, 2, command.id);
      return step(stmts_->update_modes, "cannot record the modes of a session");
    }
    case Command::Kind::end_session: {
      sqlite3_stmt* s = stmts_->end_session.get();
      sql::bind_text_static(s, 1, command.utc);
      sqlite3_bind_int64(s, 2, command.t.count());
      sqlite3_bind_int64(s, 3, command.id);
      return step(stmts_->end_session, "cannot record the session end");
    }
    case Command::Kind::event: {
      sqlite3_stmt* s = stmts_->insert_event.get();
      if (command.event_session) {
        sqlite3_bind_int64(s, 1, *command.event_session);
      } else {
        sqlite3_bind_null(s, 1);
      }
      sqlite3_bind_int64(s, 2, command.event.t.count());
      if (command.event.tick) {
        sqlite3_bind_int64(s, 3, static_cast<sqlite3_int64>(*command.event.tick));
      } else {
        sqlite3_bind_null(s, 3);
      }
      sql::bind_text_static(s, 4, command.event.kind);
      sql::bind_text_static(s, 5, command.event.detail_json);
      return step(stmts_->insert_event, "cannot record an event");
    }
    case Command::Kind::model: {
      const ModelRecord& m = command.model;
      sqlite3_stmt* s = stmts_->insert_model.get();
      const std::string trained_on = ids_json(m.trained_on);
      sqlite3_bind_int64(s, 1, command.id);
      sql::bind_text_static(s, 2, command.utc);
      sql::bind_text_static(s, 3, m.name);
      if (m.session_id) {
        sqlite3_bind_int64(s, 4, *m.session_id);
      } else {
        sqlite3_bind_null(s, 4);
      }
      sql::bind_text_static(s, 5, trained_on);
      sqlite3_bind_int64(s, 6, m.units);
      sql::bind_text_static(s, 7, m.model_json);
      return step(stmts_->insert_model, "cannot save the model");
    }
    case Command::Kind::begin_episode: {
      const EpisodeStart& e = command.episode_start;
      sqlite3_stmt* s = stmts_->insert_episode.get();
      sqlite3_bind_int64(s, 1, command.id);
      if (command.event_session) {
        sqlite3_bind_int64(s, 2, *command.event_session);
      } else {
        sqlite3_bind_null(s, 2);
      }
      sql::bind_text_static(s, 3, e.kind);
      if (e.parent) {
        sqlite3_bind_int64(s, 4, *e.parent);
      } else {
        sqlite3_bind_null(s, 4);
      }
      sql::bind_text_static(s, 5, e.operator_name);
      sql::bind_text_static(s, 6, command.utc);
      sqlite3_bind_int64(s, 7, static_cast<sqlite3_int64>(e.start_tick));
      sqlite3_bind_int64(s, 8, e.start_t.count());
      auto opt = [s](int idx, bool present, double v) {
        if (present && std::isfinite(v)) {
          sqlite3_bind_double(s, idx, v);
        } else {
          sqlite3_bind_null(s, idx);
        }
      };
      const bool pose = e.start_pose.has_value();
      opt(9, pose, pose ? e.start_pose->x_m : 0.0);
      opt(10, pose, pose ? e.start_pose->y_m : 0.0);
      opt(11, pose, pose ? e.start_pose->heading_rad : 0.0);
      sqlite3_bind_int64(s, 12, e.units_start);
      sql::bind_text_static(s, 13, e.note);
      return step(stmts_->insert_episode, "cannot record the episode start");
    }
    case Command::Kind::frame: {
      const FrameRecord& f = *command.frame;
      sqlite3_stmt* s = stmts_->insert_frame.get();
      sqlite3_bind_int64(s, 1, command.id);
      sqlite3_bind_int64(s, 2, command.t.count());
      if (f.tick) {
        sqlite3_bind_int64(s, 3, static_cast<sqlite3_int64>(*f.tick));
      } else {
        sqlite3_bind_null(s, 3);
      }
      sqlite3_bind_int64(s, 4, f.capture_t.count());
      sqlite3_bind_int64(s, 5, f.width);
      sqlite3_bind_int64(s, 6, f.height);
      sql::bind_text_static(s, 7, f.format);
      for (int i = 0; i < 4; ++i) {
        if (f.intrinsics) {
          sqlite3_bind_double(s, 8 + i, (*f.intrinsics)[static_cast<std::size_t>(i)]);
        } else {
          sqlite3_bind_null(s, 8 + i);
        }
      }
      sqlite3_bind_blob(s, 12, f.data.data(), static_cast<int>(f.data.size()), SQLITE_STATIC);
      return step(stmts_->insert_frame, "cannot record a camera frame");
    }
    case Command::Kind::end_episode: {
      const EpisodeEnd& e = command.episode_end;
      sqlite3_stmt* s = stmts_->end_episode.get();
      sql::bind_text_static(s, 1, command.utc);
      sqlite3_bind_int64(s, 2, static_cast<sqlite3_int64>(e.end_tick));
      sqlite3_bind_int64(s, 3, e.end_t.count());
      sql::bind_text_static(s, 4, e.outcome);
      sql::bind_text_static(s, 5, e.reason);
      sql::bind_text_static(s, 6, e.note);
      sql::bind_text_static(s, 7, e.note);
      sql::bind_text_static(s, 8, e.note);
      sqlite3_bind_int(s, 9, e.discarded ? 1 : 0);
      sqlite3_bind_int64(s, 10, e.units_end);
      sqlite3_bind_int64(s, 11, command.id);
      return step(stmts_->end_episode, "cannot record the episode end");
    }
  }
  return {};
}

common::Result<void> Store::insert_sample(const Slot& slot) {
  if (auto r = begin(); !r) return r;
  sqlite3_stmt* s = stmts_->insert_sample.get();
  codec::RowText text;
  int rc = codec::bind_sample(s, slot.session, slot.sample, text);
  if (rc == SQLITE_OK) {
    rc = sqlite3_step(s);
    if (rc == SQLITE_DONE) rc = SQLITE_OK;
  }
  sqlite3_reset(s);
  if (rc != SQLITE_OK) {
    return sql::make_error(db_.get(), path_, rc,
                           "cannot record sample tick " + std::to_string(slot.sample.tick) + " of session " +
                               std::to_string(slot.session));
  }
  // Keep sessions.modes_seen current; a new mode is rare, so this is cheap.
  const std::string_view mode = codec::mode_view(slot.sample.mode);
  std::vector<std::string>& seen = modes_seen_[slot.session];
  if (std::find(seen.begin(), seen.end(), mode) == seen.end()) {
    seen.emplace_back(mode);
    // A replay finds the mode already known, so it rewrites the modes of
    // these sessions explicitly (the UPDATE was rolled back with the batch).
    batch_new_modes_.push_back(slot.session);
    return write_modes(slot.session);
  }
  return {};
}

common::Result<void> Store::write_modes(SessionId session) {
  const auto seen = modes_seen_.find(session);
  if (seen == modes_seen_.end()) return {};
  const std::string modes = nlohmann::json(seen->second).dump();
  sqlite3_stmt* u = stmts_->update_modes.get();
  sql::bind_text_static(u, 1, modes);
  sqlite3_bind_int64(u, 2, session);
  const int rc = sqlite3_step(u);
  sqlite3_reset(u);
  sqlite3_clear_bindings(u);
  if (rc != SQLITE_DONE) return sql::make_error(db_.get(), path_, rc, "cannot record the modes of a session");
  return {};
}

common::Result<void> Store::commit() {
  if (auto r = db_.exec("COMMIT", "cannot commit a batch of samples"); !r) return r;
  in_txn_ = false;
  commits_.fetch_add(1, std::memory_order_relaxed);
  if (!writing_ok_.load(std::memory_order_relaxed)) {
    spdlog::info("store: {}: writing again after a failure", path_);
  }
  writing_ok_.store(true, std::memory_order_release);
  return {};
}

void Store::rollback() noexcept {
  // A failed statement or COMMIT can leave the transaction open, and a failed
  // BEGIN leaves none: end it only when SQLite says one is open.
  if (sqlite3_get_autocommit(db_.get()) == 0) (void)db_.exec("ROLLBACK", "rollback");
  in_txn_ = false;
}

common::Result<void> Store::replay_batch() {
  if (auto r = begin(); !r) return r;
  // Commands first, then samples: the order the writer normally uses within
  // one pass. Samples never depend on a command of their own batch (a
  // session's samples may even be drained before its begin command).
  for (const Command& c : batch_commands_) {
    if (auto r = execute(c); !r) return r;
  }
  for (const Slot& slot : batch_samples_) {
    if (auto r = insert_sample(slot); !r) return r;
  }
  for (const SessionId session : batch_new_modes_) {
    if (auto r = write_modes(session); !r) return r;
  }
  return commit();
}

int Store::retry_batch(common::Error& error) {
  const auto max_backoff = std::chrono::milliseconds(std::max(options_.retry_max_backoff_ms, 0));
  auto backoff = std::min(std::chrono::milliseconds(std::max(options_.retry_initial_backoff_ms, 0)), max_backoff);
  for (int attempt = 1; attempt <= options_.retry_attempts; ++attempt) {
    // Only a lock held elsewhere goes away by itself; a full disk, a
    // read-only file or corruption would fail the same way again.
    if (error.code != "db_locked") return -(attempt - 1);
    spdlog::warn("store: {}; replaying the batch in {} ms (attempt {} of {})", error.message, backoff.count(),
                 attempt, options_.retry_attempts);
    if (options_.retry_sleep) {
      options_.retry_sleep(backoff);
    } else {
      std::this_thread::sleep_for(backoff);
    }
    backoff = std::min(backoff * 2, max_backoff);
    batch_retries_.fetch_add(1, std::memory_order_relaxed);
    auto r = replay_batch();
    if (r) {
      spdlog::info("store: {}: batch of {} samples written on attempt {}", path_, batch_samples_.size(), attempt);
      return attempt;
    }
    error = std::move(r).error();
    rollback();
  }
  return -options_.retry_attempts;
}

void Store::fail_transaction(common::Error error, int retries) {
  rollback();
  failed_commits_.fetch_add(1, std::memory_order_relaxed);
  if (writing_ok_.exchange(false, std::memory_order_acq_rel)) {
    spdlog::error("store: {} (the batch is lost after {} retries; writing continues with the next one)",
                  error.message, retries);
  }
  std::lock_guard lock(mutex_);
  last_error_ = std::move(error);
}

void Store::report_overflow(std::optional<common::Error>& batch_error) {
  const std::uint64_t dropped = dropped_full_.load(std::memory_order_relaxed);
  if (dropped == reported_overflow_) return;
  const auto now = std::chrono::steady_clock::now();
  if (reported_overflow_ != 0 && now - overflow_reported_at_ < std::chrono::seconds(1)) return;
  const std::uint64_t fresh = dropped - reported_overflow_;
  spdlog::warn("store: {}: queue full, {} samples dropped ({} in total)", path_, fresh, dropped);
  Event e;
  e.kind = "store_overflow";
  e.t = common::Duration(last_sample_t_ns_.load(std::memory_order_relaxed));
  e.detail_json = nlohmann::json{{"dropped", fresh}, {"dropped_total", dropped}}.dump();
  const SessionId s = session_.load(std::memory_order_acquire);
  Command c;
  c.kind = Command::Kind::event;
  if (s != 0) c.event_session = s;
  c.event = std::move(e);
  // Written with the batch (and replayed with it), not counted as a queued
  // command: flush() does not wait for it.
  batch_commands_.push_back(std::move(c));
  if (!batch_error) {
    if (auto r = execute(batch_commands_.back()); !r) batch_error = std::move(r).error();
  }
  reported_overflow_ = dropped;
  overflow_reported_at_ = now;
}

void Store::run() noexcept {
  std::vector<Command> commands;
  std::uint64_t tail = tail_.load(std::memory_order_relaxed);
  std::uint64_t commands_in_txn = 0;  // queued commands in the batch (flush() counts them)
  // The first failure of the open batch; the batch stops writing at once
  // and is rolled back, then retried or given up in finish_txn.
  std::optional<common::Error> batch_error;

  // Ends the current batch: commit it (unless it already failed), retry it
  // on a lock, then account for every sample and command it held and wake
  // flush(). Samples are counted lost only when the batch is given up.
  auto finish_txn = [&] {
    if (in_txn_ && !batch_error) {
      if (auto r = commit(); !r) batch_error = std::move(r).error();
    }
    int retries = 0;
    if (batch_error) {
      rollback();
      const int outcome = retry_batch(*batch_error);
      if (outcome > 0) batch_error.reset();
      retries = -outcome;
    }
    const auto taken = static_cast<std::uint64_t>(batch_samples_.size());
    if (batch_error) {
      fail_transaction(std::move(*batch_error), retries);
      write_failed_.fetch_add(taken, std::memory_order_relaxed);
    } else {
      committed_.fetch_add(taken, std::memory_order_release);
      frames_committed_.fetch_add(static_cast<std::uint64_t>(std::count_if(
                                      batch_commands_.begin(), batch_commands_.end(),
                                      [](const Command& c) { return c.kind == Command::Kind::frame; })),
                                  std::memory_order_relaxed);
      if (!batch_samples_.empty()) {
        last_committed_tick_.store(static_cast<std::int64_t>(batch_samples_.back().sample.tick),
                                   std::memory_order_release);
      }
    }
    done_.store(tail, std::memory_order_release);
    {
      std::lock_guard lock(mutex_);
      commands_done_ += commands_in_txn;
    }
    done_cv_.notify_all();
    commands_in_txn = 0;
    batch_samples_.clear();
    batch_commands_.clear();
    batch_new_modes_.clear();
    batch_error.reset();
  };

  for (;;) {
    bool stopping = false;
    bool flush = false;
    {
      std::lock_guard lock(mutex_);
      commands.swap(commands_);
      frames_queued_ = 0;
      stopping = stop_;
      flush = flush_requested_;
    }
    bool worked = !commands.empty();
    for (Command& c : commands) {
      ++commands_in_txn;
      // Kept even after a failure: a retry replays the whole batch.
      batch_commands_.push_back(std::move(c));
      if (batch_error) continue;
      if (auto r = execute(batch_commands_.back()); !r) batch_error = std::move(r).error();
    }
    commands.clear();

    const std::uint64_t head = head_.load(std::memory_order_acquire);
    while (tail < head && batch_samples_.size() < options_.max_batch_samples) {
      // Copied before the slot is handed back to the producer, so that a
      // batch rolled back on a lock can be replayed.
      batch_samples_.push_back(ring_[tail & mask_]);
      if (!batch_error) {
        if (auto r = insert_sample(batch_samples_.back()); !r) batch_error = std::move(r).error();
      }
      ++tail;
      if ((tail & 63) == 0) tail_.store(tail, std::memory_order_release);
      worked = true;
    }
    tail_.store(tail, std::memory_order_release);
    report_overflow(batch_error);

    const bool ring_empty = tail == head_.load(std::memory_order_acquire);
    const bool due = batch_samples_.size() >= options_.max_batch_samples ||
                     std::chrono::steady_clock::now() - txn_started_ >= options_.commit_interval;
    const bool batch_open = commands_in_txn > 0 || !batch_samples_.empty() || !batch_commands_.empty();
    if (batch_error || (in_txn_ && (due || flush || stopping)) || (!in_txn_ && batch_open)) {
      finish_txn();
    }
    if (flush && ring_empty) {
      std::lock_guard lock(mutex_);
      if (commands_.empty()) flush_requested_ = false;
    }
    if (stopping && ring_empty && !in_txn_) {
      std::lock_guard lock(mutex_);
      if (commands_.empty()) break;
      continue;
    }
    if (!worked) {
      auto wait = options_.idle_poll;
      if (in_txn_) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            options_.commit_interval - (std::chrono::steady_clock::now() - txn_started_));
        wait = std::clamp(left, std::chrono::milliseconds(0), wait);
      }
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, wait, [&] { return stop_ || flush_requested_ || !commands_.empty(); });
    }
  }
  done_.store(tail, std::memory_order_release);
  done_cv_.notify_all();
}

}  // namespace store
