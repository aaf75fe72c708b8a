#include "obms/control/recording.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "learn/model.hpp"
#include "proto/messages.hpp"
#include "obms/control/supervisor.hpp"
#include "store/reader.hpp"
#include "store/retrain.hpp"

namespace obms {

namespace {

using proto::Json;
using common::Error;
using Outcome = std::optional<common::Result<Json>>;

template <class T>
Json or_null(const std::optional<T>& v) {
  return v ? Json(*v) : Json(nullptr);
}

Json session_json(const store::SessionInfo& s) {
  Json end_t = s.end_t ? Json(common::to_seconds(*s.end_t)) : Json(nullptr);
  return Json{{"id", s.id},
              {"start_utc", s.start_utc},
              {"end_utc", or_null(s.end_utc)},
              {"start_t", common::to_seconds(s.start_t)},
              {"end_t", end_t},
              {"operator", s.operator_name},
              {"note", s.note},
              {"modes", s.modes_seen},
              {"samples", s.sample_count},
              {"learning_samples", s.learning_samples},
              {"first_tick", or_null(s.first_tick)},
              {"last_tick", or_null(s.last_tick)}};
}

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
         std::holds_alternative<ReplayStopCmd>(c) || std::holds_alternative<RetrainCmd>(c);
}

void Recording::broadcast(Json event) {
  LoopReply reply;
  reply.client_id = 0;  // the server sends client 0's lines to everyone
  reply.message = std::move(event);
  board_.push_reply(std::move(reply));
}

void Recording::log(std::string kind, std::uint64_t tick, common::Duration t, Json detail) noexcept {
  try {
    store::Event e;
    e.kind = std::move(kind);
    e.t = t;
    e.tick = tick;
    e.detail_json = detail.dump();
    (void)store_.log_event(std::move(e));
  } catch (const std::exception& ex) {
    spdlog::error("store: cannot log an event: {}", ex.what());
  }
}

common::Result<void> Recording::on_start(Supervisor& sup, Snapshot& snap) {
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
  info.start_t = sup.now();
  auto id = open_session(store_, sup.learner().model(), std::move(info));
  if (!id) return id.error();
  SessionOpened opened{ReplyTo{}, *id, std::nullopt};
  if (auto c = complete(sup, opened, snap); !c) return c.error();
  return {};
}

Outcome Recording::execute(Supervisor& sup, const LoopRequest& r) {
  const ReplyTo to{r.client_id, r.id};
  if (const auto* c = std::get_if<SessionListCmd>(&r.command)) {
    // The reply must fit in one line of at most max_line_bytes (clients drop
    // longer ones, PROTOCOL.md section 1); 512 bytes are kept for the reply's
    // envelope (type, id, current, more, next_before).
    const std::size_t budget = config_.server.max_line_bytes - 512;
    sup.worker().post([&store = store_, to, cmd = *c, budget, current = store_.current_session()]() -> Completion {
      (void)store.flush(std::chrono::seconds(5));  // the rows queued so far, e.g. a session just started
      auto reader = store::Reader::open(store.path());
      if (!reader) return AnswerReady{to, Error{"store_fault", reader.error().message}};
      auto page = reader->sessions_page(cmd.before, cmd.limit);
      if (!page) return AnswerReady{to, Error{"store_fault", page.error().message}};
      // Newest first into the budget; the oldest that do not fit are left for
      // the next page (a session object with a 1024-byte note of escapes can
      // take several kB, so the count alone cannot bound the line).
      std::vector<Json> kept;
      std::size_t bytes = 0;
      bool more = page->more;
      for (auto it = page->sessions.rbegin(); it != page->sessions.rend(); ++it) {
        Json j = session_json(*it);
        const std::size_t size = j.dump().size() + 1;  // and its comma
        if (bytes + size > budget && !kept.empty()) {  // one always goes, or paging would stall
          more = true;
          break;
        }
        bytes += size;
        kept.push_back(std::move(j));
      }
      Json list = Json::array();
      for (auto it = kept.rbegin(); it != kept.rend(); ++it) list.push_back(std::move(*it));
      const Json next_before = more ? list.front()["id"] : Json();
      return AnswerReady{to, Json{{"sessions", std::move(list)},
                                  {"current", or_null(current)},
                                  {"more", more},
                                  {"next_before", next_before}}};
    });
    return std::nullopt;
  }
  if (const auto* c = std::get_if<SessionStartCmd>(&r.command)) {
    store::SessionStart info;
    info.operator_name = c->operator_name;
    info.note = c->note;
    info.robot_json = robot_json_;
    info.world_json = world_json_;
    info.start_t = sup.now();
    // The network is copied here and serialised on the worker.
    sup.worker().post([&store = store_, to, model = sup.learner().model(), info = std::move(info)]() mutable -> Completion {
      const auto before = store.current_session();
      return SessionOpened{to, open_session(store, model, std::move(info)), before};
    });
    return std::nullopt;
  }
  if (std::holds_alternative<SessionStopCmd>(r.command)) {
    const auto id = store_.current_session();
    if (!id) return common::Result<Json>(Error{"no_session", "no session is open (send session_start)"});
    if (auto e = store_.end_session(sup.now()); !e) return common::Result<Json>(Error{"store_fault", e.error().message});
    sup.set_session(0);
    spdlog::info("recording session {} ended", *id);
    return common::Result<Json>(Json{{"session", *id}});
  }
  if (const auto* c = std::get_if<ReplayCmd>(&r.command)) {
    if (!sup.modes().idle()) {
      return common::Result<Json>(
          Error{"wrong_mode", "replay is only allowed in idle (mode is " + std::string(sup.modes().name()) + ")"});
    }
    // Committed first, so a session that just ended is complete in the file.
    sup.worker().post([&store = store_, to, session = c->session, rate = c->rate]() -> Completion {
      (void)store.flush(std::chrono::seconds(10));
      auto replayer = store::Replayer::open(store.path(), session, rate);
      if (!replayer) {
        const auto& code = replayer.error().code;
        return ReplayOpened{to, Error{code == "no_session" ? "no_session" : "store_fault", replayer.error().message}};
      }
      if (replayer->session().sample_count == 0) {
        return ReplayOpened{to, Error{"no_session", "session " + std::to_string(session) + " has no samples to replay"}};
      }
      return ReplayOpened{to, std::make_shared<store::Replayer>(std::move(replayer).value())};
    });
    return std::nullopt;
  }
  if (std::holds_alternative<ReplayStopCmd>(r.command)) return sup.end_replay();
  if (const auto* c = std::get_if<RetrainCmd>(&r.command)) return retrain(sup, r, *c);
  return common::Result<Json>(Error{"internal", "not a recording request"});
}

common::Result<Json> Recording::complete(Supervisor& sup, SessionOpened& c, Snapshot& snap) {
  if (!c.session) return c.session.error();
  const auto id = *c.session;
  snap.session_id = id;
  // Which sessions were taught with a perturbation: its settings open every session.
  logged_teaching_changes_ = snap.teaching.changes;
  log_teaching(sup, snap, "session_start", snap.tick + 1);
  logged_units_ = snap.units;  // units are counted from the session's start on
  spdlog::info("recording session {} in {}", id, store_.path());
  return Json{{"session", id}, {"ended", or_null(c.ended)}};
}

common::Result<Json> Recording::complete(Supervisor& sup, ReplayOpened& c) {
  if (!c.replayer) return c.replayer.error();
  return sup.begin_replay(std::move(*c.replayer));  // checks the mode again: it may have changed meanwhile
}

Outcome Recording::retrain(Supervisor& sup, const LoopRequest& r, const RetrainCmd& c) {
  if (retrain_running_->exchange(true)) {
    return common::Result<Json>(Error{"busy", "a retrain is already running; wait for its reply"});
  }
  const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / c.name);
  sup.worker().post([&store = store_, to = ReplyTo{r.client_id, r.id}, c, path, running = retrain_running_]() -> Completion {
    // The flag is cleared before any answer, so a client's next retrain is not "busy".
    struct Clear {
      std::atomic<bool>& flag;
      ~Clear() { flag = false; }
    } clear{*running};
    (void)store.flush(std::chrono::seconds(10));
    auto result = store::retrain(store.path(), c.request);
    if (!result) {
      const auto& code = result.error().code;
      const std::string wire = code == "no_session" || code == "no_samples" ? code
                               : code.rfind("db_", 0) == 0                 ? "store_fault"
                                                                           : "retrain_failed";
      return AnswerReady{to, Error{wire, result.error().message}};
    }
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (auto w = learn::save_model(result->model, path); !w) return AnswerReady{to, Error{"model_io", w.error().message}};
    auto text = learn::model_to_string(result->model);
    if (!text) return AnswerReady{to, Error{"internal", text.error().message}};
    const auto units = static_cast<std::uint32_t>(result->model.network.units());
    auto mid = store.save_model({c.name, *text, units, c.request.sessions, store.current_session()});
    if (!mid) return AnswerReady{to, Error{"store_fault", mid.error().message}};
    spdlog::info("retrained from {} session(s): {} observations, {} units -> {}", c.request.sessions.size(),
                 result->observations, units, path.string());
    Json out{{"path", path.string()},   {"model_id", *mid},          {"units", units},
             {"observations", result->observations}, {"skipped", result->skipped},
             {"trained_on", c.request.sessions}, {"loaded", false}};
    if (!c.load) return AnswerReady{to, std::move(out)};
    // Loading is the control thread's (idle only, with the lease): it gets
    // the trained network in memory, not a file to read.
    return ModelRead{to, c.name, path.string(), std::move(result->model), std::move(out)};
  });
  return std::nullopt;
}

void Recording::log_model(Supervisor& sup, const Snapshot& snap, const char* action) {
  auto text = learn::model_to_string(sup.learner().model());
  if (!text) return;
  // The next sample (tick + 1) is the first one the new network sees.
  log("model", snap.tick + 1, sup.now(), Json{{"action", action}, {"learner", *text}});
}

void Recording::log_compass_reference(double heading_deg, std::uint64_t tick, common::Duration t) noexcept {
  // The sample of `tick` is the first one measured from this heading
  // (store/retrain.hpp applies it from there on).
  try {
    log("model", tick, t, Json{{"action", "compass_reference"}, {"heading_deg", heading_deg}});
  } catch (const std::exception& e) {
    spdlog::error("store: cannot log the compass reference: {}", e.what());
  }
}

void Recording::model_replaced(Supervisor& sup, const Snapshot& snap) { log_model(sup, snap, "load"); }

void Recording::log_teaching(Supervisor& sup, const Snapshot& snap, const char* cause, std::uint64_t tick) {
  try {
    Json detail = teaching_json(snap);
    detail.erase("active");
    detail["cause"] = cause;
    log("teaching", tick, sup.now(), std::move(detail));
  } catch (const std::exception& e) {
    spdlog::error("store: cannot log the teaching settings: {}", e.what());
  }
}

void Recording::after_command(Supervisor& sup, const Command& c, bool ok, Snapshot& snap) {
  if (!ok) return;
  if (std::holds_alternative<ModelResetCmd>(c)) log_model(sup, snap, "reset");
  if (std::holds_alternative<ModelConsolidateCmd>(c)) {
    // No learner text: retraining reproduces the refit by consolidating its
    // own network at this tick (store/retrain.hpp), under any parameters.
    log("model", snap.tick + 1, sup.now(), Json{{"action", "consolidate"}});
  }
  if (std::holds_alternative<SetLearningCmd>(c) && snap.teaching.changes != logged_teaching_changes_) {
    // perturb_* fields (re)configured the perturbation (and restarted its RNG);
    // the next sample (tick + 1) is the first one with the new settings.
    logged_teaching_changes_ = snap.teaching.changes;
    log_teaching(sup, snap, "set_learning", snap.tick + 1);
  }
}

void Recording::on_lease_change(Supervisor& sup, const OperatorLease& lease, const Snapshot& snap) noexcept {
  log("connection", snap.tick, sup.now(), Json{{"lease_holder", lease.holder()}, {"lease_epoch", lease.epoch()}});
}

void Recording::on_tick(Supervisor& sup, Snapshot& snap) noexcept {
  const common::Duration now = snap.t;
  // Events for the database (the live state, never the replayed one).
  const std::uint64_t tick = snap.tick;
  if (snap.mode_changes != logged_mode_changes_) {
    logged_mode_changes_ = snap.mode_changes;
    const std::string mode(snap.mode.view());
    log(snap.safety == SafetyState::estop ? "estop" : "mode", tick, now,
        Json{{"mode", mode}, {"previous", std::string(snap.previous_mode.view())}, {"reason", to_string(snap.mode_reason)}});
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
  if (const auto refs = sup.learner().compass_references(); refs != logged_compass_references_) {
    // Set by this tick's first frame (Learner::begin_run, then run_frame).
    logged_compass_references_ = refs;
    reference_in_force_deg_ = sup.learner().compass_reference_deg();
    log_compass_reference(reference_in_force_deg_, tick, now);
  }
  if (snap.faults != logged_faults_) {
    logged_faults_ = snap.faults;
    log("fault", tick, now, Json{{"message", std::string(snap.fault.view())}});
  }
  const auto live_units = static_cast<std::uint32_t>(sup.learner().units());
  if (live_units != logged_units_) {
    if (live_units > logged_units_) log("unit", tick, now, Json{{"units", live_units}, {"added", live_units - logged_units_}});
    logged_units_ = live_units;
  }
  snap.session_id = session;
  check_health(sup);
}

void Recording::check_health(Supervisor& sup) noexcept {
  // About once a second of control time.
  if (health_countdown_ > 0) {
    --health_countdown_;
    return;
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
      broadcast(proto::to_json(proto::StoreFaultEvent{message}));
    } catch (const std::exception& e) {
      spdlog::error("store_fault event: {}", e.what());
    }
    // Safety rule (PROTOCOL.md 11.3): a robot moving without its record stops.
    sup.stop_for_store_fault();
  } else if (!failing && store_fault_ && st.writing_ok) {
    store_fault_ = false;
    fault_flag_ = false;
    spdlog::info("store: writing works again");
    try {
      broadcast(proto::to_json(proto::StoreOkEvent{}));
    } catch (const std::exception& e) {
      spdlog::error("store_ok event: {}", e.what());
    }
  }
}

Json Recording::status_json() const {
  const store::StoreStats st = store_.stats();
  const auto err = store_.last_error();
  const auto session = store_.current_session();
  return Json{{"file", store_.path()},
              {"session", or_null(session)},
              {"writing_ok", st.writing_ok && !fault_flag_.load()},
              {"error", err && (fault_flag_.load() || !st.writing_ok) ? Json(err->message) : Json(nullptr)},
              {"committed", st.committed},
              {"dropped", st.dropped_full},
              {"write_failed", st.write_failed}};
}

}  // namespace obms
