#include "obms/recording.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "learn/model.hpp"
#include "store/reader.hpp"
#include "store/retrain.hpp"
#include "obms/supervisor.hpp"

namespace obms {

namespace {

using proto::Json;

Json error_json(std::string_view code, std::string_view message) {
  return Json{{"code", code}, {"message", message}};
}

bool is_error(const Json& j) { return j.is_object() && j.size() == 2 && j.contains("code") && j.contains("message"); }

Json or_null(const std::optional<std::string>& s) { return s ? Json(*s) : Json(nullptr); }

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

// Same rule as model_save/model_load (Supervisor): a file inside [model] dir.
bool valid_model_name(const std::string& s) {
  if (s.empty() || s.size() > 128 || s.front() == '.') return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

std::string_view mode_view(const store::ModeName& m) {
  std::size_t n = 0;
  while (n < m.size() && m[n] != '\0') ++n;
  return {m.data(), n};
}

}  // namespace

Recording::Recording(store::Store& store, Blackboard& board, const Config& config, std::string robot_json,
                     std::string world_json)
    : store_(store),
      board_(board),
      config_(config),
      robot_json_(std::move(robot_json)),
      world_json_(std::move(world_json)),
      worker_([this] { worker_main(); }) {}

Recording::~Recording() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  worker_.join();
}

bool Recording::handles(std::string_view t) noexcept {
  return t == "session_start" || t == "session_stop" || t == "session_list" || t == "replay" || t == "replay_stop" ||
         t == "retrain" || t == "_replay_ready" || t == "_retrain_load";
}

Json Recording::deferred_reply() { return Json{{"__deferred", true}}; }

bool Recording::is_deferred(const Json& result) noexcept {
  return result.is_object() && result.size() == 1 && result.contains("__deferred");
}

void Recording::post(std::function<void()> job) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
}

void Recording::worker_main() {
  for (;;) {
    std::function<void()> job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stop_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stop_ and nothing left
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job();
  }
}

void Recording::reply_later(std::uint64_t client, std::optional<std::uint64_t> id, Json result) {
  if (!id) return;
  LoopReply reply;
  reply.client_id = client;
  reply.message = proto::make_reply(*id, std::move(result));
  board_.push_reply(std::move(reply));
}

void Recording::error_later(std::uint64_t client, std::optional<std::uint64_t> id, const common::Error& error) {
  LoopReply reply;
  reply.client_id = client;
  reply.message = proto::make_error(id, error.code, error.message);
  board_.push_reply(std::move(reply));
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

Json Recording::start_session(Supervisor& sup, std::string operator_name, std::string note) {
  auto text = learn::model_to_string(sup.learner_.model());
  if (!text) return error_json("internal", "cannot encode the learner for the session: " + text.error().message);
  const auto before = store_.current_session();
  store::SessionStart info;
  info.operator_name = std::move(operator_name);
  info.note = std::move(note);
  info.robot_json = robot_json_;
  info.world_json = world_json_;
  info.learner_json = std::move(*text);
  info.start_t = sup.clock_.now();
  auto id = store_.start_session(std::move(info));
  if (!id) return error_json("store_fault", store_.path() + ": " + id.error().message);
  sup.snapshot_.session_id = *id;
  // Which sessions were taught with a perturbation: its settings open every session.
  logged_teaching_changes_ = sup.snapshot_.teaching.changes;
  log_teaching(sup, "session_start", sup.snapshot_.tick + 1);
  // Units are counted from the session's start on.
  logged_units_ = sup.snapshot_.units;
  spdlog::info("recording session {} in {}", *id, store_.path());
  return Json{{"session", *id}, {"ended", before ? Json(*before) : Json(nullptr)}};
}

common::Result<void> Recording::on_start(Supervisor& sup) {
  lease_epoch_ = 0;
  logged_mode_changes_ = sup.snapshot_.mode_changes;
  logged_faults_ = sup.snapshot_.faults;
  if (!config_.store.auto_session) {
    spdlog::info("recording to {}: no session until a client sends session_start ([store] auto_session = false)",
                 store_.path());
    return {};
  }
  Json r = start_session(sup, "", "obms started");
  if (is_error(r)) return common::fail(r["code"].get<std::string>(), r["message"].get<std::string>());
  return {};
}

Json Recording::execute(Supervisor& sup, const LoopRequest& r, bool is_holder) {
  const auto& t = r.type;
  if (t == "session_list") {
    const auto path = store_.path();
    const auto current = store_.current_session();
    post([this, client = r.client_id, id = r.id, path, current] {
      (void)store_.flush(std::chrono::seconds(5));  // the rows queued so far, e.g. a session just started
      auto reader = store::Reader::open(path);
      if (!reader) return error_later(client, id, common::Error{"store_fault", reader.error().message});
      auto sessions = reader->sessions();
      if (!sessions) return error_later(client, id, common::Error{"store_fault", sessions.error().message});
      Json list = Json::array();
      for (const auto& s : *sessions) list.push_back(session_json(s));
      reply_later(client, id, Json{{"sessions", std::move(list)}, {"current", current ? Json(*current) : Json(nullptr)}});
    });
    return deferred_reply();
  }
  if (t == "_replay_ready") return begin_replay(sup, r, is_holder);
  if (t == "_retrain_load") return finish_retrain_load(sup, r, is_holder);
  if (!is_holder) return error_json("forbidden", t + " needs the operator lease (it was lost or taken over)");
  if (t == "session_start") {
    std::string op;
    if (proto::has(r.body, "operator")) {
      auto o = proto::get_string(r.body, "operator", 64, "session_start");
      if (!o) return error_json(o.error().code, o.error().message);
      op = *o;
    } else if (r.body.contains("_lease_name") && r.body["_lease_name"].is_string()) {
      op = r.body["_lease_name"].get<std::string>();
    }
    std::string note;
    if (proto::has(r.body, "note")) {
      auto n = proto::get_string(r.body, "note", 1024, "session_start");
      if (!n) return error_json(n.error().code, n.error().message);
      note = *n;
    }
    return start_session(sup, std::move(op), std::move(note));
  }
  if (t == "session_stop") {
    const auto id = store_.current_session();
    if (!id) return error_json("no_session", "no session is open (send session_start)");
    if (auto e = store_.end_session(sup.clock_.now()); !e) return error_json("store_fault", e.error().message);
    sup.snapshot_.session_id = 0;
    spdlog::info("recording session {} ended", *id);
    return Json{{"session", *id}};
  }
  if (t == "replay") {
    auto sid = proto::get_uint(r.body, "session", proto::kMaxJsonInteger, "replay");
    if (!sid) return error_json(sid.error().code, sid.error().message);
    double rate = 1.0;
    if (proto::has(r.body, "rate")) {
      auto x = proto::get_number(r.body, "rate", 0.0, 1000.0, "replay");
      if (!x) return error_json(x.error().code, x.error().message);
      rate = *x;
    }
    if (sup.current_name() != "idle") {
      return error_json("wrong_mode", "replay is only allowed in idle (mode is " + std::string(sup.current_name()) + ")");
    }
    // Committed first, so a session that just ended is complete in the file.
    post([this, client = r.client_id, id = r.id, session = static_cast<std::int64_t>(*sid), rate] {
      (void)store_.flush(std::chrono::seconds(10));
      auto reader = store::Reader::open(store_.path());
      if (!reader) return error_later(client, id, common::Error{"store_fault", reader.error().message});
      auto info = reader->session(session);
      if (!info) {
        const std::string code = info.error().code == "no_session" ? "no_session" : "store_fault";
        return error_later(client, id, common::Error{code, info.error().message});
      }
      auto cursor = reader->samples(session);
      if (!cursor) return error_later(client, id, common::Error{"store_fault", cursor.error().message});
      ReplayState state;
      state.session = session;
      state.rate = rate;
      store::Sample s;
      for (;;) {
        auto more = cursor->next(s);
        if (!more) return error_later(client, id, common::Error{"store_fault", more.error().message});
        if (!*more) break;
        state.samples.push_back(s);
      }
      if (state.samples.empty()) {
        return error_later(client, id, common::Error{"no_session", "session " + std::to_string(session) + " has no samples to replay"});
      }
      {
        std::lock_guard lock(pending_mutex_);
        pending_replay_ = std::move(state);
      }
      LoopRequest ready;
      ready.client_id = client;
      ready.lease_holder = true;
      ready.id = id;
      ready.type = "_replay_ready";
      board_.push_request(std::move(ready));
    });
    return deferred_reply();
  }
  if (t == "replay_stop") {
    if (!replay_.active) return error_json("wrong_mode", "no replay is running");
    const Json result{{"session", replay_.session}, {"played", replay_.next}};
    end_replay(sup, "stopped", ModeReason::replay_end);
    return result;
  }
  if (t == "retrain") return retrain_request(sup, r);
  return error_json("unknown_type", "no request '" + t + "'");
}

Json Recording::begin_replay(Supervisor& sup, const LoopRequest& r, bool is_holder) {
  (void)r;  // the reply goes to r by process_requests
  std::optional<ReplayState> state;
  {
    std::lock_guard lock(pending_mutex_);
    state.swap(pending_replay_);
  }
  if (!state) return error_json("internal", "replay: the loaded session went missing");
  if (!is_holder) return error_json("forbidden", "replay needs the operator lease (it was lost or taken over)");
  if (sup.current_name() != "idle") {
    return error_json("wrong_mode", "replay is only allowed in idle (mode is " + std::string(sup.current_name()) + ")");
  }
  sup.zero_now();
  const std::string_view before = sup.current_name();
  replay_ = std::move(*state);
  replay_.active = true;
  replay_.next = 0;
  replay_.origin.reset();
  sup.snapshot_.previous_mode.set(before);
  sup.snapshot_.mode.set("replay");
  sup.snapshot_.mode_reason = ModeReason::replay;
  ++sup.snapshot_.mode_changes;
  spdlog::info("mode {} -> replay (session {}, rate {}, {} samples)", before, replay_.session, replay_.rate,
               replay_.samples.size());
  if (sup.mode_callback_) sup.mode_callback_("replay");
  return Json{{"session", replay_.session}, {"rate", replay_.rate}, {"samples", replay_.samples.size()}};
}

void Recording::end_replay(Supervisor& sup, const char* reason, ModeReason mode_reason) noexcept {
  if (!replay_.active) return;
  const std::int64_t session = replay_.session;
  const std::uint64_t played = replay_.next;
  replay_.active = false;
  replay_.samples.clear();
  replay_.samples.shrink_to_fit();
  sup.snapshot_.replay = {};
  if (sup.safety_ == SafetyState::normal) {
    sup.snapshot_.previous_mode.set("replay");
    sup.snapshot_.mode.set("idle");
    sup.snapshot_.mode_reason = mode_reason;
    ++sup.snapshot_.mode_changes;
    if (sup.mode_callback_) sup.mode_callback_("idle");
  }
  spdlog::info("replay of session {} ended ({}, {} samples played)", session, reason, played);
  try {
    broadcast(proto::make_event("replay_end", Json{{"session", session}, {"played", played}, {"reason", reason}}));
  } catch (const std::exception& e) {
    spdlog::error("replay_end event: {}", e.what());
  }
}

Json Recording::set_mode_in_replay(Supervisor& sup, const Json& body) {
  auto name = proto::get_string(body, "mode", 24, "set_mode");
  if (!name) return error_json(name.error().code, name.error().message);
  if (*name != "idle") return error_json("illegal_transition", "replay -> " + *name + " is not allowed: set idle first (it ends the replay)");
  end_replay(sup, "stopped", ModeReason::request);
  return Json{{"mode", "idle"}, {"previous", "replay"}};
}

Json Recording::retrain_request(Supervisor& sup, const LoopRequest& r) {
  (void)sup;
  const Json& b = r.body;
  if (!b.contains("sessions")) return error_json("missing_field", "retrain.sessions: required (an array of session ids)");
  if (!b["sessions"].is_array() || b["sessions"].empty() || b["sessions"].size() > 64) {
    return error_json("bad_field", "retrain.sessions: must be an array of 1..64 session ids");
  }
  store::RetrainRequest req;
  for (const auto& v : b["sessions"]) {
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() > 0)) {
      return error_json("bad_field", "retrain.sessions: " + v.dump() + " is not a session id (a positive integer)");
    }
    req.sessions.push_back(v.get<std::int64_t>());
  }
  std::string preset;
  if (proto::has(b, "preset")) {
    auto p = proto::get_string(b, "preset", 16, "retrain");
    if (!p) return error_json(p.error().code, p.error().message);
    if (!learn::RanParams::preset(*p)) return error_json("bad_field", "retrain.preset: '" + *p + "' (paper, platt or teach)");
    preset = *p;
  }
  if (proto::has(b, "set") && !b["set"].is_object()) {
    return error_json("bad_field", "retrain.set: must be an object of parameter name -> number");
  }
  if (!preset.empty() || (proto::has(b, "set") && !b["set"].empty())) {
    // `set` alone starts from the project's default preset, teach.
    learn::RanParams p = learn::RanParams::preset(preset.empty() ? "teach" : preset).value();
    if (proto::has(b, "set")) {
      for (const auto& [k, v] : b["set"].items()) {
        if (!v.is_number()) return error_json("bad_field", "retrain.set." + k + ": " + v.dump() + " is not a number");
        if (auto s = p.set(k, v.dump()); !s) return error_json("bad_field", "retrain.set." + k + ": " + s.error().message);
      }
    }
    if (auto v = p.validate(); !v) return error_json("bad_field", "retrain.set: " + v.error().message);
    req.params = p;
    req.fresh = true;
  }
  req.consolidate = req.params && req.params->keep_samples > 0;
  if (proto::has(b, "consolidate")) {
    auto c = proto::get_bool(b, "consolidate", "retrain");
    if (!c) return error_json(c.error().code, c.error().message);
    req.consolidate = *c;
  }
  std::string name = "retrain-" + std::to_string(req.sessions.front()) + ".json";
  if (proto::has(b, "name")) {
    auto n = proto::get_string(b, "name", 128, "retrain");
    if (!n) return error_json(n.error().code, n.error().message);
    name = *n;
  }
  if (!valid_model_name(name)) {
    return error_json("bad_field", "retrain.name: '" + name + "' is not a model name (letters, digits, '.', '_', '-', not starting with '.')");
  }
  bool load = false;
  if (proto::has(b, "load")) {
    auto l = proto::get_bool(b, "load", "retrain");
    if (!l) return error_json(l.error().code, l.error().message);
    load = *l;
  }
  if (retrain_running_.exchange(true)) return error_json("busy", "a retrain is already running; wait for its reply");
  const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / name);
  post([this, client = r.client_id, id = r.id, req = std::move(req), path, name, load] {
    // The flag is cleared before any answer, so a client's next retrain is not "busy".
    auto error_later = [this](std::uint64_t c, std::optional<std::uint64_t> i, const common::Error& e) {
      retrain_running_ = false;
      Recording::error_later(c, i, e);
    };
    (void)store_.flush(std::chrono::seconds(10));
    auto result = store::retrain(store_.path(), req);
    if (!result) {
      const auto& c = result.error().code;
      const std::string code = c == "no_session" ? "no_session" : c.rfind("db_", 0) == 0 ? "store_fault" : "retrain_failed";
      return error_later(client, id, common::Error{code, result.error().message});
    }
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (auto w = learn::save_model(result->model, path); !w) {
      return error_later(client, id, common::Error{"model_io", w.error().message});
    }
    auto text = learn::model_to_string(result->model);
    if (!text) return error_later(client, id, common::Error{"internal", text.error().message});
    const auto units = static_cast<std::uint32_t>(result->model.network.units());
    auto mid = store_.save_model({name, *text, units, req.sessions, store_.current_session()});
    if (!mid) return error_later(client, id, common::Error{"store_fault", mid.error().message});
    spdlog::info("retrained from {} session(s): {} observations, {} units -> {}", req.sessions.size(),
                 result->observations, units, path.string());
    Json out{{"path", path.string()},   {"model_id", *mid},          {"units", units},
             {"observations", result->observations}, {"skipped", result->skipped},
             {"trained_on", req.sessions}, {"loaded", false}};
    retrain_running_ = false;
    if (!load) return reply_later(client, id, std::move(out));
    LoopRequest finish;
    finish.client_id = client;
    finish.lease_holder = true;
    finish.id = id;
    finish.type = "_retrain_load";
    finish.body = Json{{"path", path.string()}, {"name", name}, {"result", std::move(out)}};
    board_.push_request(std::move(finish));
  });
  return deferred_reply();
}

Json Recording::finish_retrain_load(Supervisor& sup, const LoopRequest& r, bool is_holder) {
  Json out = r.body["result"];
  if (!is_holder) return error_json("forbidden", "retrain load needs the operator lease (it was lost); the model is saved as " + r.body["path"].get<std::string>());
  if (sup.current_name() != "idle") {
    return error_json("wrong_mode", "retrain load is only allowed in idle; the model is saved as " + r.body["path"].get<std::string>());
  }
  if (auto l = sup.learner_.load(r.body["path"].get<std::string>()); !l) return error_json(l.error().code, l.error().message);
  sup.model_name_ = r.body["name"].get<std::string>();
  log_model(sup, "load");
  out["loaded"] = true;
  return out;
}

void Recording::log_model(Supervisor& sup, const char* action) {
  auto text = learn::model_to_string(sup.learner_.model());
  if (!text) return;
  // The next sample (tick + 1) is the first one the new network sees.
  log("model", sup.snapshot_.tick + 1, sup.clock_.now(), Json{{"action", action}, {"learner", *text}});
}

void Recording::log_teaching(Supervisor& sup, const char* cause, std::uint64_t tick) {
  try {
    Json detail = teaching_json(sup.snapshot_);
    detail.erase("active");
    detail["cause"] = cause;
    log("teaching", tick, sup.clock_.now(), std::move(detail));
  } catch (const std::exception& e) {
    spdlog::error("store: cannot log the teaching settings: {}", e.what());
  }
}

void Recording::after_request(Supervisor& sup, const LoopRequest& r, bool failed) {
  if (failed) return;
  if (r.type == "model_reset") log_model(sup, "reset");
  if (r.type == "model_load") log_model(sup, "load");
  if (r.type == "model_consolidate") {
    // No learner text: retraining reproduces the refit by consolidating its
    // own network at this tick (store/retrain.hpp), under any parameters.
    log("model", sup.snapshot_.tick + 1, sup.clock_.now(), Json{{"action", "consolidate"}});
  }
  if (r.type == "set_learning" && sup.snapshot_.teaching.changes != logged_teaching_changes_) {
    // perturb_* fields (re)configured the perturbation (and restarted its RNG);
    // the next sample (tick + 1) is the first one with the new settings.
    logged_teaching_changes_ = sup.snapshot_.teaching.changes;
    log_teaching(sup, "set_learning", sup.snapshot_.tick + 1);
  }
}

void Recording::on_tick(Supervisor& sup) noexcept {
  Snapshot& snap = sup.snapshot_;
  const common::Duration now = snap.t;

  // Replay: stop on a stop of the real robot or the operator leaving.
  if (replay_.active) {
    if (sup.safety_ == SafetyState::estop) end_replay(sup, "estop", ModeReason::replay_end);
    else if (sup.safety_ == SafetyState::fault) end_replay(sup, "fault", ModeReason::replay_end);
    else if (sup.input_.lease_epoch != lease_epoch_) end_replay(sup, "operator_lost", ModeReason::operator_lost);
  }
  if (sup.input_.lease_epoch != lease_epoch_) {
    // The operator lease changed hands (a control client came, left or took over).
    log("connection", snap.tick, now, Json{{"lease_holder", sup.input_.holder}, {"lease_epoch", sup.input_.lease_epoch}});
  }
  lease_epoch_ = sup.input_.lease_epoch;
  if (replay_.active) {
    if (replay_.rate <= 0.0) {
      if (replay_.next >= replay_.samples.size()) {
        end_replay(sup, "finished", ModeReason::replay_end);
      } else {
        ++replay_.next;
      }
    } else {
      if (!replay_.origin) replay_.origin = now;
      const double elapsed = common::to_seconds(now - *replay_.origin) * replay_.rate;
      const common::Duration first = replay_.samples.front().frame.t;
      if (replay_.next == 0) replay_.next = 1;
      while (replay_.next < replay_.samples.size() &&
             common::to_seconds(replay_.samples[replay_.next].frame.t - first) <= elapsed + 1e-9) {
        ++replay_.next;
      }
      // The last sample was shown on the previous tick: done.
      if (replay_.next >= replay_.samples.size() && snap.replay.played >= replay_.samples.size()) {
        end_replay(sup, "finished", ModeReason::replay_end);
      }
    }
  }
  if (replay_.active) {
    const store::Sample& s = replay_.samples[replay_.next - 1];
    snap.learning = s.learning;
    snap.frame = s.frame;
    snap.wheel_cmd = s.wheel_cmd;
    snap.operator_cmd = s.operator_cmd;
    snap.learner_out = s.learner_out_rad_s;
    snap.units = s.units;
    snap.intervention = false;
    snap.replay.active = true;
    snap.replay.session = replay_.session;
    snap.replay.tick = s.tick;
    snap.replay.t = s.frame.t;
    snap.replay.mode.set(mode_view(s.mode));
    snap.replay.rate = replay_.rate;
    snap.replay.played = replay_.next;
    snap.replay.samples = replay_.samples.size();
  }

  // Events for the database (the live state, never the replayed one).
  const std::uint64_t tick = snap.tick;
  if (snap.mode_changes != logged_mode_changes_) {
    logged_mode_changes_ = snap.mode_changes;
    const std::string mode(snap.mode.view());
    log(mode == "estop" ? "estop" : "mode", tick, now,
        Json{{"mode", mode}, {"previous", std::string(snap.previous_mode.view())}, {"reason", to_string(snap.mode_reason)}});
  }
  if (snap.faults != logged_faults_) {
    logged_faults_ = snap.faults;
    log("fault", tick, now, Json{{"message", std::string(snap.fault.view())}});
  }
  const auto live_units = static_cast<std::uint32_t>(sup.learner_.units());
  if (live_units != logged_units_) {
    if (live_units > logged_units_) log("unit", tick, now, Json{{"units", live_units}, {"added", live_units - logged_units_}});
    logged_units_ = live_units;
  }
  snap.session_id = store_.current_session().value_or(0);

  // Store health, about once a second of control time.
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
      broadcast(proto::make_event("store_fault", Json{{"message", message}}));
    } catch (const std::exception& e) {
      spdlog::error("store_fault event: {}", e.what());
    }
    // Safety rule (PROTOCOL.md 11.3): a robot moving without its record stops.
    if (sup.safety_ == SafetyState::normal && sup.mode_ != nullptr && sup.mode_->moves()) {
      sup.zero_now();
      sup.need_neutral_ = true;
      sup.stop_seq_ = sup.input_.seq;
      sup.change_mode(sup.modes_.find("idle"), ModeReason::store_fault);
      snap.wheel_cmd = {};
    }
  } else if (!failing && store_fault_ && st.writing_ok) {
    store_fault_ = false;
    fault_flag_ = false;
    spdlog::info("store: writing works again");
    try {
      broadcast(proto::make_event("store_ok", Json::object()));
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
              {"session", session ? Json(*session) : Json(nullptr)},
              {"writing_ok", st.writing_ok && !fault_flag_.load()},
              {"error", err && (fault_flag_.load() || !st.writing_ok) ? Json(err->message) : Json(nullptr)},
              {"committed", st.committed},
              {"dropped", st.dropped_full},
              {"write_failed", st.write_failed}};
}

}  // namespace obms
