#include "obms/net/request_decoder.hpp"

#include "learn/ran.hpp"
#include "obms/config.hpp"
#include "proto/text.hpp"

namespace obms {

namespace {

using proto::Json;
using common::Result;

common::Error bad_name(std::string_view where, const std::string& name) {
  return common::Error{"bad_field", std::string(where) + ".name: '" + name +
                                        "' is not a model name (letters, digits, '.', '_', '-', not starting with '.')"};
}

Result<Command> decode_set_learning(const Json& b) {
  SetLearningCmd c;
  COMMON_TRY_VAR(on, proto::get_bool(b, "on", "set_learning"));
  c.on = *on;
  if (proto::has(b, "perturb_turn")) {
    COMMON_TRY_VAR(v, proto::get_number(b, "perturb_turn", 0.0, TeachingConfig::kMaxFraction, "set_learning"));
    c.perturb_turn = *v;
  }
  if (proto::has(b, "perturb_tau_s")) {
    COMMON_TRY_VAR(v, proto::get_number(b, "perturb_tau_s", 0.0, TeachingConfig::kMaxTauS, "set_learning"));
    if (!(*v > 0.0)) return common::Error{"bad_field", "set_learning.perturb_tau_s: must be > 0 s, got 0"};
    c.perturb_tau_s = *v;
  }
  if (b.contains("perturb_max")) {
    c.perturb_max_given = true;
    if (!b["perturb_max"].is_null()) {  // null: back to the default, 2.5 x perturb_turn (at most 0.5)
      COMMON_TRY_VAR(v, proto::get_number(b, "perturb_max", 0.0, TeachingConfig::kMaxFraction, "set_learning"));
      c.perturb_max = *v;
    }
  }
  if (proto::has(b, "perturb_seed")) {
    COMMON_TRY_VAR(v, proto::get_uint(b, "perturb_seed", proto::kMaxJsonInteger, "set_learning"));
    c.perturb_seed = *v;
  }
  return Command{std::move(c)};
}

Result<Command> decode_model_file(std::string_view type, const Json& b) {
  std::string name = "model.json";
  if (type == "model_load" || proto::has(b, "name")) {
    COMMON_TRY_VAR(n, proto::get_string(b, "name", 128, type));
    name = *n;
  }
  if (!valid_model_name(name)) return bad_name(type, name);
  if (type == "model_save") return Command{ModelSaveCmd{name}};
  return Command{ModelLoadCmd{name}};
}

Result<Command> decode_sim_place(const Json& b) {
  SimPlaceCmd c;
  COMMON_TRY_VAR(x, proto::get_number(b, "x", -1e6, 1e6, "sim_place"));
  COMMON_TRY_VAR(y, proto::get_number(b, "y", -1e6, 1e6, "sim_place"));
  COMMON_TRY_VAR(h, proto::get_number(b, "heading_deg", -1e6, 1e6, "sim_place"));
  c.x_m = *x;
  c.y_m = *y;
  c.heading_deg = *h;
  return Command{c};
}

// Every field optional (default 0): `odometry_reset {}` is "this is the origin".
Result<Command> decode_odometry_reset(const Json& b) {
  OdometryResetCmd c;
  auto field = [&b](const char* key, double& out) -> Result<void> {
    if (!proto::has(b, key)) return {};
    COMMON_TRY_VAR(v, proto::get_number(b, key, -1e6, 1e6, "odometry_reset"));
    out = *v;
    return {};
  };
  COMMON_TRY(field("x", c.x_m));
  COMMON_TRY(field("y", c.y_m));
  COMMON_TRY(field("heading_deg", c.heading_deg));
  return Command{c};
}

Result<Command> decode_session_start(const Json& b, const DecodeContext& ctx) {
  SessionStartCmd c;
  c.operator_name = ctx.client_name;
  if (proto::has(b, "operator")) {
    COMMON_TRY_VAR(o, proto::get_text(b, "operator", 64, "session_start"));
    c.operator_name = *o;
  }
  if (proto::has(b, "note")) {
    COMMON_TRY_VAR(n, proto::get_text(b, "note", 1024, "session_start"));
    c.note = *n;
  }
  return Command{std::move(c)};
}

Result<Command> decode_replay(const Json& b) {
  ReplayCmd c;
  COMMON_TRY_VAR(sid, proto::get_uint(b, "session", proto::kMaxJsonInteger, "replay"));
  c.session = static_cast<std::int64_t>(*sid);
  if (proto::has(b, "rate")) {
    COMMON_TRY_VAR(x, proto::get_number(b, "rate", 0.0, 1000.0, "replay"));
    c.rate = *x;
  }
  return Command{c};
}

Result<Command> decode_session_list(const Json& b) {
  SessionListCmd c;
  if (proto::has(b, "before")) {
    COMMON_TRY_VAR(v, proto::get_uint(b, "before", proto::kMaxJsonInteger, "session_list"));
    c.before = static_cast<std::int64_t>(*v);
  }
  if (proto::has(b, "limit")) {
    COMMON_TRY_VAR(v, proto::get_uint(b, "limit", SessionListCmd::kMaxLimit, "session_list"));
    if (*v < 1) return common::Error{"bad_field", "session_list.limit: must be in [1, 1000], got 0"};
    c.limit = static_cast<std::size_t>(*v);
  }
  return Command{c};
}

Result<Command> decode_retrain(const Json& b) {
  RetrainCmd c;
  auto& req = c.request;
  if (!b.contains("sessions")) return common::Error{"missing_field", "retrain.sessions: required (an array of session ids)"};
  if (!b["sessions"].is_array() || b["sessions"].empty() || b["sessions"].size() > 64) {
    return common::Error{"bad_field", "retrain.sessions: must be an array of 1..64 session ids"};
  }
  for (const auto& v : b["sessions"]) {
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() > 0)) {
      return common::Error{"bad_field", "retrain.sessions: " + v.dump() + " is not a session id (a positive integer)"};
    }
    req.sessions.push_back(v.get<std::int64_t>());
  }
  std::string preset;
  if (proto::has(b, "preset")) {
    COMMON_TRY_VAR(p, proto::get_string(b, "preset", 16, "retrain"));
    if (!learn::RanParams::preset(*p)) return common::Error{"bad_field", "retrain.preset: '" + *p + "' (paper, platt or teach)"};
    preset = *p;
  }
  if (proto::has(b, "set") && !b["set"].is_object()) {
    return common::Error{"bad_field", "retrain.set: must be an object of parameter name -> number"};
  }
  if (!preset.empty() || (proto::has(b, "set") && !b["set"].empty())) {
    // `set` alone starts from the project's default preset, teach.
    learn::RanParams p = learn::RanParams::preset(preset.empty() ? "teach" : preset).value();
    if (proto::has(b, "set")) {
      for (const auto& [k, v] : b["set"].items()) {
        if (!v.is_number()) return common::Error{"bad_field", "retrain.set." + k + ": " + v.dump() + " is not a number"};
        if (auto s = p.set(k, v.dump()); !s) return common::Error{"bad_field", "retrain.set." + k + ": " + s.error().message};
      }
    }
    if (auto v = p.validate(); !v) return common::Error{"bad_field", "retrain.set: " + v.error().message};
    req.params = p;
    req.fresh = true;
  }
  req.consolidate = req.params && req.params->keep_samples > 0;
  if (proto::has(b, "consolidate")) {
    COMMON_TRY_VAR(k, proto::get_bool(b, "consolidate", "retrain"));
    req.consolidate = *k;
  }
  c.name = "retrain-" + std::to_string(req.sessions.front()) + ".json";
  if (proto::has(b, "name")) {
    COMMON_TRY_VAR(n, proto::get_string(b, "name", 128, "retrain"));
    c.name = *n;
  }
  if (!valid_model_name(c.name)) return bad_name("retrain", c.name);
  if (proto::has(b, "load")) {
    COMMON_TRY_VAR(l, proto::get_bool(b, "load", "retrain"));
    c.load = *l;
  }
  return Command{std::move(c)};
}

Result<Command> decode_episode_start(const Json& b, const DecodeContext& ctx) {
  EpisodeStartCmd c;
  c.operator_name = ctx.client_name;
  COMMON_TRY_VAR(kind, proto::get_string(b, "kind", 24, "episode_start"));
  const auto k = startable_kind(*kind);
  if (!k) {
    return common::Error{"bad_field", "episode_start.kind: '" + *kind +
                                          "' (demonstration, trial or reset; a correction begins when the operator "
                                          "takes over a trial)"};
  }
  c.kind = *k;
  if (proto::has(b, "note")) {
    COMMON_TRY_VAR(n, proto::get_text(b, "note", 1024, "episode_start"));
    c.note = *n;
  }
  return Command{std::move(c)};
}

Result<Command> decode_episode_end(const Json& b) {
  EpisodeEndCmd c;
  COMMON_TRY_VAR(outcome, proto::get_string(b, "outcome", 16, "episode_end"));
  const auto o = outcome_of(*outcome);
  if (!o) return common::Error{"bad_field", "episode_end.outcome: '" + *outcome + "' (success, failure or aborted)"};
  c.outcome = *o;
  if (proto::has(b, "reason")) {
    COMMON_TRY_VAR(r, proto::get_text(b, "reason", 64, "episode_end"));
    c.reason = *r;
  }
  if (proto::has(b, "note")) {
    COMMON_TRY_VAR(n, proto::get_text(b, "note", 1024, "episode_end"));
    c.note = *n;
  }
  if (proto::has(b, "discard")) {
    COMMON_TRY_VAR(d, proto::get_bool(b, "discard", "episode_end"));
    c.discard = *d;
  }
  return Command{std::move(c)};
}

Result<std::optional<double>> decode_sent_ms(const Json& b, std::string_view type) {
  if (!proto::has(b, "sent_ms")) return std::optional<double>{};  // optional: older clients do not stamp
  COMMON_TRY_VAR(v, proto::get_number(b, "sent_ms", 0.0, static_cast<double>(proto::kMaxJsonInteger), type));
  return std::optional<double>{*v};
}

Result<IoRequest> decode_drive(const Json& b) {
  DriveRequest d;
  COMMON_TRY_VAR(sent, decode_sent_ms(b, "drive"));
  d.sent_ms = *sent;
  COMMON_TRY_VAR(seq, proto::get_uint(b, "seq", proto::kMaxJsonInteger, "drive"));
  d.seq = *seq;
  const bool wheel_fields = proto::has(b, "left") || proto::has(b, "right");
  const bool body_fields = proto::has(b, "linear_m_s") || proto::has(b, "angular_rad_s");
  if (wheel_fields && body_fields) {
    return common::Error{"bad_field",
                         "drive: give either left/right [rad/s] or linear_m_s/angular_rad_s [m/s, rad/s], not both"};
  }
  if (!wheel_fields && !body_fields) {
    return common::Error{"missing_field",
                         "drive.left: required (drive needs left and right [rad/s], or linear_m_s and angular_rad_s)"};
  }
  constexpr double m = DriveRequest::kFieldMax;
  d.body = body_fields;
  COMMON_TRY_VAR(a, proto::get_number(b, d.body ? "linear_m_s" : "left", -m, m, "drive"));
  COMMON_TRY_VAR(c, proto::get_number(b, d.body ? "angular_rad_s" : "right", -m, m, "drive"));
  d.left_rad_s = *a;
  d.right_rad_s = *c;
  return IoRequest{d};
}

}  // namespace

Result<IoRequest> decode_io_request(std::string_view t, const Json& b) {
  if (t == "ping") {
    COMMON_TRY_VAR(sent, decode_sent_ms(b, "ping"));
    return IoRequest{PingRequest{*sent}};
  }
  if (t == "status") return IoRequest{StatusRequest{}};
  if (t == "subscribe") {
    COMMON_TRY_VAR(rate, proto::get_number(b, "rate_hz", 0.0, 1000.0, "subscribe"));
    return IoRequest{SubscribeRequest{*rate}};
  }
  if (t == "drive") return decode_drive(b);
  if (t == "release") return IoRequest{ReleaseRequest{}};
  if (t == "step") {
    COMMON_TRY_VAR(tick, proto::get_uint(b, "tick", proto::kMaxJsonInteger, "step"));
    return IoRequest{StepRequest{*tick}};
  }
  return common::Error{"unknown_type", "no request '" + std::string(t) + "' (PROTOCOL.md section 7)"};
}

bool valid_model_name(std::string_view s) noexcept {
  if (s.empty() || s.size() > 128 || s.front() == '.') return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

Result<Command> decode_command(std::string_view t, const Json& b, const DecodeContext& ctx) {
  if (t == "set_mode") {
    COMMON_TRY_VAR(name, proto::get_string(b, "mode", 24, "set_mode"));
    return Command{SetModeCmd{*name}};
  }
  if (t == "set_learning") return decode_set_learning(b);
  if (t == "estop") return Command{EstopCmd{}};
  if (t == "reset") return Command{ResetCmd{}};
  if (t == "model_info") return Command{ModelInfoCmd{}};
  if (t == "model_save" || t == "model_load") return decode_model_file(t, b);
  if (t == "model_reset") return Command{ModelResetCmd{}};
  if (t == "model_consolidate") return Command{ModelConsolidateCmd{}};
  if (t == "lockstep") {
    COMMON_TRY_VAR(en, proto::get_bool(b, "enable", "lockstep"));
    return Command{LockstepCmd{*en}};
  }
  if (t == "odometry_reset") return decode_odometry_reset(b);
  if (t == "sim_place") return decode_sim_place(b);
  if (t == "sim_noise") {
    COMMON_TRY_VAR(s, proto::get_number(b, "scale", 0.0, 100.0, "sim_noise"));
    return Command{SimNoiseCmd{*s}};
  }
  if (t == "sim_reseed") {
    COMMON_TRY_VAR(s, proto::get_uint(b, "seed", proto::kMaxJsonInteger, "sim_reseed"));
    return Command{SimReseedCmd{*s}};
  }
  if (t == "session_start") return decode_session_start(b, ctx);
  if (t == "session_stop") return Command{SessionStopCmd{}};
  if (t == "session_list") return decode_session_list(b);
  if (t == "replay") return decode_replay(b);
  if (t == "replay_stop") return Command{ReplayStopCmd{}};
  if (t == "retrain") return decode_retrain(b);
  if (t == "episode_start") return decode_episode_start(b, ctx);
  if (t == "episode_end") return decode_episode_end(b);
  if (t == "episode_list") {
    EpisodeListCmd c;
    if (proto::has(b, "session")) {
      COMMON_TRY_VAR(sid, proto::get_uint(b, "session", proto::kMaxJsonInteger, "episode_list"));
      c.session = static_cast<std::int64_t>(*sid);
    }
    return Command{c};
  }
  return common::Error{"unknown_type", "no request '" + std::string(t) + "' (PROTOCOL.md section 7)"};
}

}  // namespace obms
