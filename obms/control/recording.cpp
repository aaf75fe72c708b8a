#include "obms/control/recording.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "learn/model.hpp"
#include "proto/messages.hpp"
#include "obms/learner.hpp"
#include "store/event_detail.hpp"
#include "store/reader.hpp"
#include "store/retrain.hpp"

namespace obms {

namespace {

using common::Error;
using Code = proto::ErrorCode;

// Serialises the learner and queues the session row (worker, or start-up).
common::Result<store::SessionId> open_session(store::Store& store, const learn::Model& model, store::SessionStart info) {
  auto text = learn::model_to_string(model);
  if (!text) return Error{"internal", "cannot encode the learner for the session: " + text.error().message};
  info.learner_json = std::move(*text);
  auto id = store.start_session(std::move(info));
  if (!id) return Error{"store_fault", store.path() + ": " + id.error().message};
  return *id;
}

}  // namespace

Recording::Recording(store::Store& store, Blackboard& board, const Config& config, std::string robot_json,
                     std::string world_json)
    : store_(store),
      board_(board),
      config_(config),
      robot_json_(std::move(robot_json)),
      world_json_(std::move(world_json)) {}

bool Recording::handles(const Command& c) noexcept {
  return std::holds_alternative<SessionStartCmd>(c) || std::holds_alternative<SessionStopCmd>(c) ||
         std::holds_alternative<SessionListCmd>(c) || std::holds_alternative<ReplayCmd>(c) ||
         std::holds_alternative<RetrainCmd>(c) || std::holds_alternative<EpisodeListCmd>(c);
}

void Recording::broadcast(proto::ServerEvent event) {
  // The server sends client 0's lines to everyone.
  board_.push_reply(LoopReply{0, std::nullopt, std::move(event)});
}

void Recording::log(std::string kind, std::uint64_t tick, common::Duration t, std::string detail_json) noexcept {
  try {
    store::Event e;
    e.kind = std::move(kind);
    e.t = t;
    e.tick = tick;
    e.detail_json = std::move(detail_json);
    (void)store_.log_event(std::move(e));
  } catch (const std::exception& ex) {
    spdlog::error("store: cannot log an event: {}", ex.what());
  }
}

common::Result<void> Recording::on_start(const ControlView& view, Snapshot& snap) {
  logged_mode_changes_ = snap.mode_changes;
  logged_faults_ = snap.faults;
  if (!config_.store.auto_session) {
    spdlog::info("recording to {}: no session until a client sends session_start ([store] auto_session = false)",
                 store_.path());
    return {};
  }
  // Before the control loop runs: serialising here delays no tick.
  store::SessionStart info;
  info.note = "obms started";
  info.robot_json = robot_json_;
  info.world_json = world_json_;
  info.start_t = view.now;
  auto id = open_session(store_, view.learner.model(), std::move(info));
  if (!id) return id.error();
  SessionOpened opened{ReplyTo{}, *id, std::nullopt};
  (void)session_opened(view, opened, snap);  // cannot fail: the id is there
  return {};
}

std::optional<Answer> Recording::execute(const ControlView& view, const LoopRequest& r, Snapshot& snap) {
  const ReplyTo to{r.client_id, r.id};
  if (const auto* c = std::get_if<SessionListCmd>(&r.command)) {
    worker_->post([&store = store_, to, cmd = *c, current = store_.current_session()]() -> Completion {
      (void)store.flush(std::chrono::seconds(5));  // the rows queued so far, e.g. a session just started
      auto reader = store::Reader::open(store.path());
      if (!reader) return AnswerReady{to, reply_error(reader.error(), Code::store_fault)};
      auto page = reader->sessions_page(cmd.before, cmd.limit);
      if (!page) return AnswerReady{to, reply_error(page.error(), Code::store_fault)};
      SessionListResult list;
      list.sessions = std::move(page->sessions);
      // The list shows none of a session's JSON columns: they stay here.
      for (auto& session : list.sessions) {
        session.robot_json.clear();
        session.world_json.clear();
        session.learner_json.clear();
      }
      list.current = current;
      list.more = page->more;
      return AnswerReady{to, std::move(list)};
    }, to);
    return std::nullopt;
  }
  if (const auto* c = std::get_if<EpisodeListCmd>(&r.command)) {
    const auto session = c->session ? c->session : store_.current_session();
    if (!session) return refuse(Code::no_session, "episode_list: no session is open; name one (session_list)");
    worker_->post([&store = store_, to, session = *session]() -> Completion {
      (void)store.flush(std::chrono::seconds(5));  // the episodes queued so far
      auto reader = store::Reader::open(store.path());
      if (!reader) return AnswerReady{to, reply_error(reader.error(), Code::store_fault)};
      if (auto info = reader->session(session); !info) {
        return AnswerReady{to, reply_error(info.error(), Code::store_fault, {Code::no_session})};
      }
      auto rows = reader->episodes(session);
      if (!rows) return AnswerReady{to, reply_error(rows.error(), Code::store_fault)};
      return AnswerReady{to, EpisodeListResult{session, std::move(*rows)}};
    }, to);
    return std::nullopt;
  }
  if (const auto* c = std::get_if<SessionStartCmd>(&r.command)) {
    store::SessionStart info;
    info.operator_name = c->operator_name;
    info.note = c->note;
    info.robot_json = robot_json_;
    info.world_json = world_json_;
    info.start_t = view.now;
    // The network is copied here and serialised on the worker.
    worker_->post([&store = store_, to, model = view.learner.model(), info = std::move(info)]() mutable -> Completion {
      const auto before = store.current_session();
      return SessionOpened{to, open_session(store, model, std::move(info)), before};
    }, to);
    return std::nullopt;
  }
  if (std::holds_alternative<SessionStopCmd>(r.command)) {
    const auto id = store_.current_session();
    if (!id) return refuse(Code::no_session, "no session is open (send session_start)");
    if (auto e = store_.end_session(view.now); !e) return reply_error(e.error(), Code::store_fault);
    snap.session_id = 0;
    spdlog::info("recording session {} ended", *id);
    return SessionStoppedResult{*id};
  }
  if (const auto* c = std::get_if<ReplayCmd>(&r.command)) {
    // Committed first, so a session that just ended is complete in the file.
    // The Supervisor enters the replay when the session is open.
    worker_->post([&store = store_, to, session = c->session, rate = c->rate]() -> Completion {
      (void)store.flush(std::chrono::seconds(10));
      auto replayer = store::Replayer::open(store.path(), session, rate);
      if (!replayer) return ReplayOpened{to, reply_error(replayer.error(), Code::store_fault, {Code::no_session})};
      if (replayer->session().sample_count == 0) {
        return ReplayOpened{to, ReplyError{Code::no_session, "session " + std::to_string(session) + " has no samples to replay"}};
      }
      return ReplayOpened{to, std::make_shared<store::Replayer>(std::move(replayer).value())};
    }, to);
    return std::nullopt;
  }
  if (const auto* c = std::get_if<RetrainCmd>(&r.command)) return retrain(r, *c);
  return refuse(Code::internal, "not a recording request");
}

Answer Recording::session_opened(const ControlView& view, SessionOpened& c, Snapshot& snap) {
  if (!c.session) return reply_error(c.session.error(), Code::store_fault, {Code::internal});
  const auto id = *c.session;
  snap.session_id = id;
  // Which sessions were taught with a perturbation: its settings open every session.
  logged_teaching_changes_ = snap.teaching.changes;
  log_teaching(view, snap, "session_start", snap.tick + 1);
  logged_units_ = snap.units;  // units are counted from the session's start on
  spdlog::info("recording session {} in {}", id, store_.path());
  return SessionStartedResult{id, c.ended};
}

std::optional<Answer> Recording::retrain(const LoopRequest& r, const RetrainCmd& c) {
  if (retrain_running_->exchange(true)) return refuse(Code::busy, "a retrain is already running; wait for its reply");
  const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / c.name);
  const ReplyTo to{r.client_id, r.id};
  worker_->post([&store = store_, to, c, path, running = retrain_running_]() -> Completion {
    // The flag is cleared before any answer, so a client's next retrain is not "busy".
    struct Clear {
      std::atomic<bool>& flag;
      ~Clear() { flag = false; }
    } clear{*running};
    (void)store.flush(std::chrono::seconds(10));
    auto result = store::retrain(store.path(), c.request);
    if (!result) {
      // The store's own failures are the store's fault; what the sessions
      // hold (none, no samples) keeps its code; the rest is the retrain's.
      const auto& e = result.error();
      return AnswerReady{to, store::sql::is_database_error(e) ? ReplyError{Code::store_fault, e.message}
                                                         : reply_error(e, Code::retrain_failed, {Code::no_session, Code::no_samples})};
    }
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (auto w = learn::save_model(result->model, path); !w) return AnswerReady{to, ReplyError{Code::model_io, w.error().message}};
    auto text = learn::model_to_string(result->model);
    if (!text) return AnswerReady{to, ReplyError{Code::internal, text.error().message}};
    const auto units = static_cast<std::uint32_t>(result->model.network.units());
    auto mid = store.save_model({c.name, *text, units, c.request.sessions, store.current_session()});
    if (!mid) return AnswerReady{to, ReplyError{Code::store_fault, mid.error().message}};
    spdlog::info("retrained from {} session(s): {} observations, {} units -> {}", c.request.sessions.size(),
                 result->observations, units, path.string());
    RetrainResult out{path.string(), *mid, units, result->observations, result->skipped,
                      std::vector<std::int64_t>(c.request.sessions.begin(), c.request.sessions.end()), false};
    if (!c.load) return AnswerReady{to, std::move(out)};
    // Loading is the control thread's (idle only, with the lease): it gets
    // the trained network in memory, not a file to read.
    return ModelRead{to, c.name, path.string(), std::move(result->model), std::move(out)};
  }, to);
  return std::nullopt;
}

void Recording::log_model(const ControlView& view, const Snapshot& snap, const char* action) {
  auto text = learn::model_to_string(view.learner.model());
  if (!text) return;
  // The next sample (tick + 1) is the first one the new network sees.
  log("model", snap.tick + 1, view.now, store::detail::model_replaced(action, *text));
}

void Recording::log_compass_reference(double heading_deg, std::uint64_t tick, common::Duration t) noexcept {
  // The sample of `tick` is the first one measured from this heading
  // (store/retrain.hpp applies it from there on).
  try {
    log("model", tick, t, store::detail::compass_reference(heading_deg));
  } catch (const std::exception& e) {
    spdlog::error("store: cannot log the compass reference: {}", e.what());
  }
}

void Recording::model_replaced(const ControlView& view, const Snapshot& snap) { log_model(view, snap, "load"); }

void Recording::log_teaching(const ControlView& view, const Snapshot& snap, const char* cause, std::uint64_t tick) {
  try {
    const TeachingSettings& t = snap.teaching;
    log("teaching", tick, view.now,
        store::detail::teaching({t.perturb_turn, t.perturb_tau_s, t.perturb_max, t.perturb_max_default, t.perturb_seed,
                                 t.scale_rad_s},
                                cause));
  } catch (const std::exception& e) {
    spdlog::error("store: cannot log the teaching settings: {}", e.what());
  }
}

void Recording::after_command(const ControlView& view, const Command& c, bool ok, Snapshot& snap) {
  if (!ok) return;
  if (std::holds_alternative<ModelResetCmd>(c)) log_model(view, snap, "reset");
  if (std::holds_alternative<ModelConsolidateCmd>(c)) {
    // No learner text: retraining reproduces the refit by consolidating its
    // own network at this tick (store/retrain.hpp), under any parameters.
    log("model", snap.tick + 1, view.now, store::detail::model_consolidated());
  }
  if (std::holds_alternative<SetLearningCmd>(c) && snap.teaching.changes != logged_teaching_changes_) {
    // perturb_* fields (re)configured the perturbation (and restarted its RNG);
    // the next sample (tick + 1) is the first one with the new settings.
    logged_teaching_changes_ = snap.teaching.changes;
    log_teaching(view, snap, "set_learning", snap.tick + 1);
  }
}

void Recording::on_lease_change(const ControlView& view, const OperatorLease& lease, const Snapshot& snap) noexcept {
  log("connection", snap.tick, view.now, store::detail::lease(lease.holder(), lease.epoch()));
}

StoreHealthChange Recording::on_tick(const ControlView& view, Snapshot& snap) noexcept {
  const common::Duration now = snap.t;
  // Events for the database (the live state, never the replayed one).
  const std::uint64_t tick = snap.tick;
  if (snap.mode_changes != logged_mode_changes_) {
    logged_mode_changes_ = snap.mode_changes;
    const std::string mode(snap.mode.view());
    log(snap.safety == SafetyState::estop ? "estop" : "mode", tick, now,
        store::detail::mode(mode, snap.previous_mode.view(), to_string(snap.mode_reason)));
  }
  const store::SessionId session = store_.current_session().value_or(0);
  if (session != reference_session_) {
    // A session that opens while a reference is in force must carry it, or
    // retraining would measure its samples from 0. The worker opens the
    // session while this thread ticks, so the sample of the tick before
    // this one may already be in it (samples are stamped when offered,
    // after on_tick): the reference of that tick, dated one tick back.
    reference_session_ = session;
    if (session != 0 && logged_compass_references_ > 0) {
      log_compass_reference(reference_in_force_deg_, tick > 0 ? tick - 1 : 0, now);
    }
  }
  if (const auto refs = view.learner.compass_references(); refs != logged_compass_references_) {
    // Set by this tick's first frame (Learner::begin_run, then run_frame).
    logged_compass_references_ = refs;
    reference_in_force_deg_ = view.learner.compass_reference_deg();
    log_compass_reference(reference_in_force_deg_, tick, now);
  }
  if (snap.faults != logged_faults_) {
    logged_faults_ = snap.faults;
    log("fault", tick, now, store::detail::fault(snap.fault.view()));
  }
  const auto live_units = static_cast<std::uint32_t>(view.learner.units());
  if (live_units != logged_units_) {
    if (live_units > logged_units_) log("unit", tick, now, store::detail::units(live_units, live_units - logged_units_));
    logged_units_ = live_units;
  }
  snap.session_id = session;
  return check_health();
}

StoreHealthChange Recording::check_health() noexcept {
  // About once a second of control time.
  if (health_countdown_ > 0) {
    --health_countdown_;
    return StoreHealthChange::none;
  }
  health_countdown_ = static_cast<std::uint64_t>(config_.control.rate_hz > 1.0 ? config_.control.rate_hz : 1.0);
  const store::StoreStats st = store_.stats();
  if (st.dropped_full != seen_dropped_) {
    spdlog::warn("store: {} samples dropped so far (the writer's queue was full)", st.dropped_full);
    seen_dropped_ = st.dropped_full;
  }
  const bool failing = !st.writing_ok || st.write_failed != seen_write_failed_;
  seen_write_failed_ = st.write_failed;
  if (failing && !store_fault_) {
    store_fault_ = true;
    fault_flag_ = true;
    std::string message = store_.path() + ": writing failed";
    if (auto e = store_.last_error()) message = e->message;
    spdlog::error("store fault: {} (recording is off)", message);
    try {
      broadcast(proto::StoreFaultEvent{message});
    } catch (const std::exception& e) {
      spdlog::error("store_fault event: {}", e.what());
    }
    // Safety rule (PROTOCOL.md 11.3): a robot moving without its record stops.
    return StoreHealthChange::failed;
  } else if (!failing && store_fault_ && st.writing_ok) {
    store_fault_ = false;
    fault_flag_ = false;
    spdlog::info("store: writing works again");
    try {
      broadcast(proto::StoreOkEvent{});
    } catch (const std::exception& e) {
      spdlog::error("store_ok event: {}", e.what());
    }
    return StoreHealthChange::recovered;
  }
  return StoreHealthChange::none;
}

common::Result<store::EpisodeId> Recording::episode_begun(store::EpisodeStart episode) {
  return store_.begin_episode(std::move(episode));
}

void Recording::episode_ended(store::EpisodeId id, store::EpisodeEnd end) noexcept {
  try {
    if (auto r = store_.end_episode(id, std::move(end)); !r) spdlog::error("store: {}", r.error().message);
  } catch (const std::exception& e) {
    spdlog::error("store: cannot record the end of episode {}: {}", id, e.what());
  }
}

StoreStatus Recording::status() const {
  const store::StoreStats st = store_.stats();
  const auto err = store_.last_error();
  StoreStatus out;
  out.file = store_.path();
  out.session = store_.current_session();
  out.writing_ok = st.writing_ok && !fault_flag_.load();
  if (err && (fault_flag_.load() || !st.writing_ok)) out.error = err->message;
  out.committed = st.committed;
  out.dropped = st.dropped_full;
  out.write_failed = st.write_failed;
  return out;
}

}  // namespace obms
