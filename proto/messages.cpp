// Typed server -> client messages (PROTOCOL.md sections 3, 4, 8, 9, 11):
// one encoder and one strict decoder per message. About 500 lines because
// each message's two directions stay next to each other so they cannot drift.

#include "proto/messages.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

namespace proto {

namespace {

// Bound for numbers with no range of their own: any finite double passes.
constexpr double kBig = 1e300;
// Longest free text accepted in a decoded field (names, reasons, messages):
// a whole line's worth, so only the framing limit applies.
constexpr std::size_t kMaxText = kDefaultMaxLineBytes;


common::Error field_error(std::string_view where, std::string_view key, std::string_view what) {
  return common::fail(std::string(code::bad_field), field_path(where, key) + ": " + std::string(what));
}

common::Error missing(std::string_view where, std::string_view key, std::string_view what) {
  return common::fail(std::string(code::missing_field), field_path(where, key) + " is required (" + std::string(what) + ")");
}

// Built element by element: nlohmann's own std::array conversion trips g++
// 12's -Wnull-dereference (a false positive inside its to_json).
Json pair_json(const std::array<double, 2>& p) { return Json::array({p[0], p[1]}); }

template <class T>
Json opt_json(const std::optional<T>& v) {
  return v ? Json(*v) : Json(nullptr);
}

common::Result<std::array<double, 2>> get_pair(const Json& j, std::string_view key, std::string_view where) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return missing(where, key, "[left, right] numbers");
  if (!it->is_array() || it->size() != 2 || !it->at(0).is_number() || !it->at(1).is_number()) {
    return field_error(where, key, "must be [left, right] numbers");
  }
  return std::array<double, 2>{it->at(0).get<double>(), it->at(1).get<double>()};
}

// [left, right] or null (absent counts as null).
common::Result<std::optional<std::array<double, 2>>> get_opt_pair(const Json& j, std::string_view key,
                                                                  std::string_view where) {
  if (!has(j, key)) return std::optional<std::array<double, 2>>{};
  COMMON_TRY_VAR(p, get_pair(j, key, where));
  return std::optional<std::array<double, 2>>{*p};
}

common::Result<std::vector<double>> get_numbers(const Json& j, std::string_view key, std::string_view where) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return missing(where, key, "an array of numbers");
  if (!it->is_array()) return field_error(where, key, "must be an array of numbers");
  std::vector<double> out;
  out.reserve(it->size());
  for (const auto& v : *it) {
    if (!v.is_number()) return field_error(where, key, "must be an array of numbers, got " + v.dump());
    out.push_back(v.get<double>());
  }
  return out;
}

common::Result<std::vector<std::string>> get_strings(const Json& j, std::string_view key, std::string_view where) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return missing(where, key, "an array of strings");
  if (!it->is_array()) return field_error(where, key, "must be an array of strings");
  std::vector<std::string> out;
  out.reserve(it->size());
  for (const auto& v : *it) {
    if (!v.is_string()) return field_error(where, key, "must be an array of strings, got " + v.dump());
    out.push_back(v.get<std::string>());
  }
  return out;
}

// A string that may be empty (messages, reasons): get_string wants 1.. bytes.
common::Result<std::string> get_text(const Json& j, std::string_view key, std::string_view where) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return missing(where, key, "a string");
  if (!it->is_string()) return field_error(where, key, "must be a string, got " + it->dump());
  std::string s = it->get<std::string>();
  if (s.size() > kMaxText) return field_error(where, key, "longer than " + std::to_string(kMaxText) + " bytes");
  return s;
}

// A string or null (absent counts as null).
common::Result<std::optional<std::string>> get_opt_text(const Json& j, std::string_view key, std::string_view where) {
  if (!has(j, key)) return std::optional<std::string>{};
  COMMON_TRY_VAR(s, get_text(j, key, where));
  return std::optional<std::string>{std::move(*s)};
}

// A whole number or null (absent counts as null).
common::Result<std::optional<std::uint64_t>> get_opt_uint(const Json& j, std::string_view key,
                                                          std::string_view where) {
  if (!has(j, key)) return std::optional<std::uint64_t>{};
  COMMON_TRY_VAR(v, get_uint(j, key, kMaxJsonInteger, where));
  return std::optional<std::uint64_t>{*v};
}

common::Result<const Json*> get_object(const Json& j, std::string_view key, std::string_view where) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return missing(where, key, "an object");
  if (!it->is_object()) return field_error(where, key, "must be an object, got " + it->dump());
  return &*it;
}

// {"client_id", "name"} or null (absent counts as null).
common::Result<std::optional<OperatorInfo>> get_opt_operator(const Json& j, std::string_view key,
                                                             std::string_view where) {
  if (!has(j, key)) return std::optional<OperatorInfo>{};
  const Json& op = j.at(key);
  if (!op.is_object()) return field_error(where, key, "must be {\"client_id\", \"name\"} or null");
  const std::string inner = field_path(where, key);
  COMMON_TRY_VAR(cid, get_uint(op, "client_id", kMaxJsonInteger, inner));
  COMMON_TRY_VAR(name, get_text(op, "name", inner));
  return std::optional<OperatorInfo>{OperatorInfo{*cid, std::move(*name)}};
}

// Checks "type" so that a decoder given the wrong message says so instead of
// reporting a missing field of the message it expected.
common::Result<void> expect_type(const Json& j, std::string_view type) {
  if (!j.is_object()) {
    return common::fail(std::string(code::bad_message), std::string(type) + ": a message must be a JSON object");
  }
  const auto it = j.find("type");
  if (it == j.end() || !it->is_string() || it->get<std::string>() != type) {
    return field_error(type, "type", "must be \"" + std::string(type) + "\", got " + (it == j.end() ? "nothing" : it->dump()));
  }
  return {};
}

}  // namespace

Json to_json(const std::optional<OperatorInfo>& op) {
  if (!op) return nullptr;
  return Json{{"client_id", op->client_id}, {"name", op->name}};
}

// ---------------------------------------------------------------------------
// Replies and errors

Json to_json(const Reply& r) { return make_reply(r.id, r.result); }

common::Result<Reply> reply_from_json(const Json& j) {
  constexpr std::string_view m = "reply";
  if (auto t = expect_type(j, m); !t) return std::move(t).error();
  Reply r;
  COMMON_TRY_VAR(id, get_uint(j, "id", kMaxJsonInteger, m));
  r.id = *id;
  COMMON_TRY_VAR(result, get_object(j, "result", m));
  r.result = **result;
  return r;
}

Json to_json(const ErrorReply& e) { return make_error(e.id, e.code, e.message); }

common::Result<ErrorReply> error_reply_from_json(const Json& j) {
  constexpr std::string_view m = "error";
  if (auto t = expect_type(j, m); !t) return std::move(t).error();
  ErrorReply e;
  COMMON_TRY_VAR(id, get_opt_uint(j, "id", m));
  e.id = *id;
  COMMON_TRY_VAR(body, get_object(j, "error", m));
  COMMON_TRY_VAR(c, get_string(**body, "code", 64, "error.error"));
  const auto parsed = error_code_from_string(*c);
  if (!parsed) return field_error("error.error", "code", "unknown error code '" + *c + "'");
  e.code = *parsed;
  COMMON_TRY_VAR(message, get_text(**body, "message", "error.error"));
  e.message = std::move(*message);
  return e;
}

// ---------------------------------------------------------------------------
// Handshake

Json to_json(const Challenge& c) { return Json{{"type", "challenge"}, {"nonce", c.nonce}}; }

common::Result<Challenge> challenge_from_json(const Json& j) {
  constexpr std::string_view m = "challenge";
  if (auto t = expect_type(j, m); !t) return std::move(t).error();
  COMMON_TRY_VAR(nonce, get_string(j, "nonce", 64, m));
  const bool hex = nonce->size() == 64 && nonce->find_first_not_of("0123456789abcdef") == std::string::npos;
  if (!hex) return field_error(m, "nonce", "must be 64 lowercase hex digits");
  return Challenge{std::move(*nonce)};
}

bool Welcome::takes_drive(std::string_view mode) const noexcept {
  if (!drive_modes) return mode == "teleop" || mode == "autonomous";
  return std::find(drive_modes->begin(), drive_modes->end(), mode) != drive_modes->end();
}

Json to_json(const Welcome& w) {
  Json j{{"type", "welcome"},
         {"version", w.version},
         {"server", w.server},
         {"client_id", w.client_id},
         {"role", to_string(w.role)},
         {"lease", w.lease},
         {"control_rate_hz", w.control_rate_hz},
         {"clock", w.clock},
         {"hal", w.hal},
         {"simulated", w.simulated},
         {"world", opt_json(w.world)},
         {"deadman_s", w.deadman_s},
         {"max_line_bytes", w.max_line_bytes},
         {"modes", w.modes},
         {"robot", Json{{"sonar_count", w.sonar_count},
                        {"sonar_angles_deg", w.sonar_angles_deg},
                        {"sonar_min_m", w.sonar_min_m},
                        {"sonar_max_m", w.sonar_max_m},
                        {"has_compass", w.has_compass},
                        {"wheel_radius_m", w.wheel_radius_m},
                        {"wheel_base_m", w.wheel_base_m},
                        {"max_wheel_speed_rad_s", w.robot_max_wheel_speed_rad_s}}},
         {"limits", Json{{"max_wheel_speed_rad_s", w.max_wheel_speed_rad_s},
                         {"max_wheel_accel_rad_s2", w.max_wheel_accel_rad_s2}}}};
  if (!w.world_starts.empty()) j["world_starts"] = w.world_starts;
  if (w.drive_modes) j["drive_modes"] = *w.drive_modes;
  if (w.max_command_age_s) j["max_command_age_s"] = *w.max_command_age_s;
  if (w.holder_silence_timeout_s) j["holder_silence_timeout_s"] = *w.holder_silence_timeout_s;
  return j;
}

common::Result<Welcome> welcome_from_json(const Json& j) {
  constexpr std::string_view m = "welcome";
  if (auto t = expect_type(j, m); !t) return std::move(t).error();
  Welcome w;
  COMMON_TRY_VAR(version, get_uint(j, "version", 1000, m));
  w.version = static_cast<std::int64_t>(*version);
  COMMON_TRY_VAR(server, get_text(j, "server", m));
  w.server = std::move(*server);
  COMMON_TRY_VAR(cid, get_uint(j, "client_id", kMaxJsonInteger, m));
  w.client_id = *cid;
  COMMON_TRY_VAR(role, get_string(j, "role", 16, m));
  const auto r = parse_role(*role);
  if (!r) return field_error(m, "role", "unknown role '" + *role + "'");
  w.role = *r;
  COMMON_TRY_VAR(lease, get_bool(j, "lease", m));
  w.lease = *lease;
  COMMON_TRY_VAR(rate, get_number(j, "control_rate_hz", 0.0, 1e6, m));
  w.control_rate_hz = *rate;
  COMMON_TRY_VAR(clock, get_string(j, "clock", 64, m));
  w.clock = std::move(*clock);
  COMMON_TRY_VAR(hal, get_string(j, "hal", 64, m));
  w.hal = std::move(*hal);
  COMMON_TRY_VAR(simulated, get_bool(j, "simulated", m));
  w.simulated = *simulated;
  COMMON_TRY_VAR(world, get_opt_text(j, "world", m));
  w.world = std::move(*world);
  if (const auto starts = j.find("world_starts"); starts != j.end()) {
    if (!starts->is_array() || starts->size() > 1024) {
      return field_error(m, "world_starts", "must be an array of at most 1024 poses");
    }
    for (std::size_t i = 0; i < starts->size(); ++i) {
      const Json& p = (*starts)[i];
      const bool ok = p.is_array() && p.size() == 3 &&
                      std::all_of(p.begin(), p.end(), [](const Json& v) { return v.is_number() && std::isfinite(v.get<double>()); });
      if (!ok) {
        return field_error(m, "world_starts[" + std::to_string(i) + "]", "must be [x, y, heading_deg], three finite numbers");
      }
      w.world_starts.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
    }
  }
  COMMON_TRY_VAR(deadman, get_number(j, "deadman_s", 0.0, kBig, m));
  w.deadman_s = *deadman;
  COMMON_TRY_VAR(max_line, get_uint(j, "max_line_bytes", kMaxJsonInteger, m));
  w.max_line_bytes = *max_line;
  COMMON_TRY_VAR(modes, get_strings(j, "modes", m));
  w.modes = std::move(*modes);
  if (has(j, "drive_modes")) {
    COMMON_TRY_VAR(drive_modes, get_strings(j, "drive_modes", m));
    w.drive_modes = std::move(*drive_modes);
  }
  if (has(j, "max_command_age_s")) {
    COMMON_TRY_VAR(age, get_number(j, "max_command_age_s", 0.0, kBig, m));
    w.max_command_age_s = *age;
  }
  if (has(j, "holder_silence_timeout_s")) {
    COMMON_TRY_VAR(silence, get_number(j, "holder_silence_timeout_s", 0.0, kBig, m));
    w.holder_silence_timeout_s = *silence;
  }

  constexpr std::string_view rm = "welcome.robot";
  COMMON_TRY_VAR(robot, get_object(j, "robot", m));
  const Json& rb = **robot;
  COMMON_TRY_VAR(sonar_count, get_uint(rb, "sonar_count", 1024, rm));
  w.sonar_count = static_cast<std::size_t>(*sonar_count);
  // One value per sonar: a shorter array would shift every later angle.
  const std::array<std::pair<std::string_view, std::vector<double>*>, 3> per_sonar{
      {{"sonar_angles_deg", &w.sonar_angles_deg}, {"sonar_min_m", &w.sonar_min_m}, {"sonar_max_m", &w.sonar_max_m}}};
  for (const auto& [key, out] : per_sonar) {
    COMMON_TRY_VAR(values, get_numbers(rb, key, rm));
    if (values->size() != w.sonar_count) {
      return field_error(rm, key, std::to_string(values->size()) + " values for sonar_count " +
                                      std::to_string(w.sonar_count));
    }
    *out = std::move(*values);
  }
  COMMON_TRY_VAR(compass, get_bool(rb, "has_compass", rm));
  w.has_compass = *compass;
  COMMON_TRY_VAR(radius, get_number(rb, "wheel_radius_m", 0.0, kBig, rm));
  w.wheel_radius_m = *radius;
  COMMON_TRY_VAR(base, get_number(rb, "wheel_base_m", 0.0, kBig, rm));
  w.wheel_base_m = *base;
  COMMON_TRY_VAR(robot_speed, get_number(rb, "max_wheel_speed_rad_s", 0.0, kBig, rm));
  w.robot_max_wheel_speed_rad_s = *robot_speed;

  constexpr std::string_view lm = "welcome.limits";
  COMMON_TRY_VAR(limits, get_object(j, "limits", m));
  COMMON_TRY_VAR(speed, get_number(**limits, "max_wheel_speed_rad_s", 0.0, kBig, lm));
  w.max_wheel_speed_rad_s = *speed;
  COMMON_TRY_VAR(accel, get_number(**limits, "max_wheel_accel_rad_s2", 0.0, kBig, lm));
  w.max_wheel_accel_rad_s2 = *accel;
  w.raw = j;
  return w;
}

// ---------------------------------------------------------------------------
// Telemetry

namespace {

Json planar_pose_json(const PlanarPose& p) { return Json{{"x", p.x_m}, {"y", p.y_m}, {"heading_deg", p.heading_deg}}; }

// `key` of `j` as a pose object; errors name `context` and the field.
common::Result<PlanarPose> planar_pose_from_json(const Json& j, std::string_view key, std::string_view context) {
  COMMON_TRY_VAR(obj, get_object(j, key, "telemetry"));
  COMMON_TRY_VAR(x, get_number(**obj, "x", -kBig, kBig, context));
  COMMON_TRY_VAR(y, get_number(**obj, "y", -kBig, kBig, context));
  COMMON_TRY_VAR(h, get_number(**obj, "heading_deg", -kBig, kBig, context));
  return PlanarPose{*x, *y, *h};
}

// The fields telemetry's `episode` object and the `episode` event share
// (PROTOCOL.md section 7.2); errors name `where`.
common::Result<EpisodeInfo> episode_head_from_json(const Json& e, std::string_view where) {
  EpisodeInfo info;
  COMMON_TRY_VAR(id, get_uint(e, "id", kMaxJsonInteger, where));
  info.id = *id;
  COMMON_TRY_VAR(kind, get_string(e, "kind", 24, where));
  info.kind = std::move(*kind);
  COMMON_TRY_VAR(parent, get_opt_uint(e, "parent", where));
  info.parent = *parent;
  COMMON_TRY_VAR(start, get_uint(e, "start_tick", kMaxJsonInteger, where));
  info.start_tick = *start;
  return info;
}

}  // namespace

Json to_json(const Telemetry& t) {
  Json j{{"type", "telemetry"}};
  j["t"] = t.t_s;
  j["tick"] = t.tick;
  j["mode"] = t.mode;
  j["learning"] = t.learning;
  j["sonar_m"] = t.sonar_m;
  j["heading_deg"] = t.heading_deg;
  j["caster_deg"] = t.caster_deg;
  j["wheel_cmd_rad_s"] = pair_json(t.wheel_cmd_rad_s);
  if (t.wheel_cmd_t_s) j["wheel_cmd_t"] = *t.wheel_cmd_t_s;
  j["wheel_meas_rad_s"] = pair_json(t.wheel_meas_rad_s);
  j["operator_cmd_rad_s"] = t.operator_cmd_rad_s ? pair_json(*t.operator_cmd_rad_s) : Json(nullptr);
  j["learner_out_rad_s"] = t.learner_out_rad_s ? pair_json(*t.learner_out_rad_s) : Json(nullptr);
  j["perturb_rad_s"] = t.perturb_rad_s ? pair_json(*t.perturb_rad_s) : Json(nullptr);
  j["bumpers"] = t.bumpers;
  j["estop"] = t.estop;
  j["fault"] = opt_json(t.fault);
  j["deadman"] = t.deadman;
  j["neutral_required"] = t.neutral_required;
  j["intervention"] = t.intervention;
  j["seq"] = opt_json(t.seq);
  j["units"] = t.units;
  j["operator"] = to_json(t.operator_info);
  j["lockstep"] = t.lockstep;
  if (t.pose) j["pose"] = planar_pose_json(*t.pose);
  if (t.truth) j["truth"] = planar_pose_json(*t.truth);
  // An open session implies a database, whatever has_store says.
  if (t.has_store || t.session_id) j["session"] = opt_json(t.session_id);
  if (t.replay) {
    const ReplayInfo& r = *t.replay;
    j["replay"] = Json{{"session", r.session}, {"tick", r.tick},     {"t", r.t_s},          {"mode", r.mode},
                       {"rate", r.rate},       {"played", r.played}, {"samples", r.samples}};
  }
  if (t.episode) {
    const EpisodeInfo& e = *t.episode;
    j["episode"] = Json{{"id", e.id}, {"kind", e.kind}, {"parent", opt_json(e.parent)}, {"start_tick", e.start_tick}};
  }
  if (t.battery) j["battery"] = to_json(*t.battery);
  j["dropped"] = t.dropped;
  return j;
}

Json to_json(const BatteryInfo& b) {
  return Json{{"level", b.level},
              {"voltage_v", opt_json(b.voltage_v)},
              {"current_a", opt_json(b.current_a)},
              {"charge", opt_json(b.charge)},
              {"temperature_c", opt_json(b.temperature_c)},
              {"average_current_a", opt_json(b.average_current_a)},
              {"remaining_s", opt_json(b.remaining_s)},
              {"reason", opt_json(b.reason)}};
}

common::Result<BatteryInfo> battery_from_json(const Json& j, std::string_view key, std::string_view where) {
  COMMON_TRY_VAR(obj, get_object(j, key, where));
  const Json& o = **obj;
  const std::string w = std::string(where) + "." + std::string(key);
  BatteryInfo b;
  COMMON_TRY_VAR(level, get_string(o, "level", 16, w));
  b.level = std::move(*level);
  const auto opt_number = [&](std::string_view k, std::optional<double>& out) -> common::Result<void> {
    if (!has(o, k)) return {};
    COMMON_TRY_VAR(v, get_number(o, k, -kBig, kBig, w));
    out = *v;
    return {};
  };
  COMMON_TRY(opt_number("voltage_v", b.voltage_v));
  COMMON_TRY(opt_number("current_a", b.current_a));
  COMMON_TRY(opt_number("charge", b.charge));
  COMMON_TRY(opt_number("temperature_c", b.temperature_c));
  COMMON_TRY(opt_number("average_current_a", b.average_current_a));
  COMMON_TRY(opt_number("remaining_s", b.remaining_s));
  COMMON_TRY_VAR(reason, get_opt_text(o, "reason", w));
  b.reason = std::move(*reason);
  return b;
}

common::Result<Telemetry> telemetry_from_json(const Json& j) {
  constexpr std::string_view m = "telemetry";
  if (auto ty = expect_type(j, m); !ty) return std::move(ty).error();
  Telemetry t;
  COMMON_TRY_VAR(ts, get_number(j, "t", -kBig, kBig, m));
  t.t_s = *ts;
  COMMON_TRY_VAR(tick, get_uint(j, "tick", kMaxJsonInteger, m));
  t.tick = *tick;
  COMMON_TRY_VAR(mode, get_string(j, "mode", 64, m));
  t.mode = *mode;
  COMMON_TRY_VAR(learning, get_bool(j, "learning", m));
  t.learning = *learning;
  COMMON_TRY_VAR(sonar, get_numbers(j, "sonar_m", m));
  t.sonar_m = std::move(*sonar);
  COMMON_TRY_VAR(heading, get_number(j, "heading_deg", -kBig, kBig, m));
  t.heading_deg = *heading;
  // Optional below (caster_deg, intervention, seq, lockstep, dropped): fields
  // PROTOCOL.md version 1 added after its first servers; absent = default.
  if (has(j, "caster_deg")) {
    COMMON_TRY_VAR(caster, get_number(j, "caster_deg", -kBig, kBig, m));
    t.caster_deg = *caster;
  }
  COMMON_TRY_VAR(cmd, get_pair(j, "wheel_cmd_rad_s", m));
  t.wheel_cmd_rad_s = *cmd;
  if (has(j, "wheel_cmd_t")) {
    COMMON_TRY_VAR(cmd_t, get_number(j, "wheel_cmd_t", -kBig, kBig, m));
    t.wheel_cmd_t_s = *cmd_t;
  }
  COMMON_TRY_VAR(meas, get_pair(j, "wheel_meas_rad_s", m));
  t.wheel_meas_rad_s = *meas;
  COMMON_TRY_VAR(op_cmd, get_opt_pair(j, "operator_cmd_rad_s", m));
  t.operator_cmd_rad_s = *op_cmd;
  COMMON_TRY_VAR(lo, get_opt_pair(j, "learner_out_rad_s", m));
  t.learner_out_rad_s = *lo;
  COMMON_TRY_VAR(pert, get_opt_pair(j, "perturb_rad_s", m));
  t.perturb_rad_s = *pert;
  COMMON_TRY_VAR(bumpers, get_uint(j, "bumpers", 0xffffffffu, m));
  t.bumpers = static_cast<std::uint32_t>(*bumpers);
  COMMON_TRY_VAR(estop, get_bool(j, "estop", m));
  t.estop = *estop;
  COMMON_TRY_VAR(fault, get_opt_text(j, "fault", m));
  t.fault = std::move(*fault);
  COMMON_TRY_VAR(deadman, get_bool(j, "deadman", m));
  t.deadman = *deadman;
  COMMON_TRY_VAR(neutral, get_bool(j, "neutral_required", m));
  t.neutral_required = *neutral;
  if (has(j, "intervention")) {
    COMMON_TRY_VAR(iv, get_bool(j, "intervention", m));
    t.intervention = *iv;
  }
  COMMON_TRY_VAR(seq, get_opt_uint(j, "seq", m));
  t.seq = *seq;
  COMMON_TRY_VAR(units, get_uint(j, "units", 0xffffffffu, m));
  t.units = static_cast<std::uint32_t>(*units);
  COMMON_TRY_VAR(op, get_opt_operator(j, "operator", m));
  t.operator_info = std::move(*op);
  if (has(j, "lockstep")) {
    COMMON_TRY_VAR(ls, get_bool(j, "lockstep", m));
    t.lockstep = *ls;
  }
  if (has(j, "pose")) {
    COMMON_TRY_VAR(pose, planar_pose_from_json(j, "pose", "telemetry.pose"));
    t.pose = *pose;
  }
  if (has(j, "truth")) {
    COMMON_TRY_VAR(truth, planar_pose_from_json(j, "truth", "telemetry.truth"));
    t.truth = *truth;
  }
  // "session": absent = no database, null = no session open (section 11.3).
  t.has_store = j.contains("session");
  COMMON_TRY_VAR(session, get_opt_uint(j, "session", m));
  t.session_id = *session;
  if (has(j, "replay")) {
    constexpr std::string_view rm = "telemetry.replay";
    COMMON_TRY_VAR(rp, get_object(j, "replay", m));
    const Json& r = **rp;
    ReplayInfo info;
    COMMON_TRY_VAR(session_played, get_uint(r, "session", kMaxJsonInteger, rm));
    info.session = *session_played;
    COMMON_TRY_VAR(rtick, get_uint(r, "tick", kMaxJsonInteger, rm));
    info.tick = *rtick;
    COMMON_TRY_VAR(rt, get_number(r, "t", -kBig, kBig, rm));
    info.t_s = *rt;
    COMMON_TRY_VAR(rmode, get_string(r, "mode", 64, rm));
    info.mode = std::move(*rmode);
    COMMON_TRY_VAR(rate, get_number(r, "rate", 0.0, kBig, rm));
    info.rate = *rate;
    COMMON_TRY_VAR(played, get_uint(r, "played", kMaxJsonInteger, rm));
    info.played = *played;
    COMMON_TRY_VAR(samples, get_uint(r, "samples", kMaxJsonInteger, rm));
    info.samples = *samples;
    t.replay = std::move(info);
  }
  if (has(j, "episode")) {
    constexpr std::string_view em = "telemetry.episode";
    COMMON_TRY_VAR(ep, get_object(j, "episode", m));
    COMMON_TRY_VAR(info, episode_head_from_json(**ep, em));
    t.episode = std::move(*info);
  }
  if (has(j, "battery")) {
    COMMON_TRY_VAR(battery, battery_from_json(j, "battery", m));
    t.battery = std::move(*battery);
  }
  if (has(j, "dropped")) {
    COMMON_TRY_VAR(d, get_uint(j, "dropped", kMaxJsonInteger, m));
    t.dropped = *d;
  }
  return t;
}

// ---------------------------------------------------------------------------
// Events

Json to_json(const ModeEvent& e) {
  return make_event(ModeEvent::kName, Json{{"mode", e.mode}, {"previous", e.previous}, {"reason", e.reason}});
}

Json to_json(const LeaseEvent& e) {
  return make_event(LeaseEvent::kName, Json{{"operator", to_json(e.operator_info)}, {"reason", e.reason}});
}

Json to_json(const LeaseLostEvent& e) {
  return make_event(LeaseLostEvent::kName, Json{{"reason", e.reason}, {"by", to_json(e.by)}});
}

Json to_json(const FaultEvent& e) { return make_event(FaultEvent::kName, Json{{"message", e.message}}); }

Json to_json(const DeadmanEvent& e) { return make_event(DeadmanEvent::kName, Json{{"t", e.t_s}}); }

Json to_json(const ShutdownEvent& e) { return make_event(ShutdownEvent::kName, Json{{"reason", e.reason}}); }

Json to_json(const ReplayEndEvent& e) {
  return make_event(ReplayEndEvent::kName, Json{{"session", e.session}, {"played", e.played}, {"reason", e.reason}});
}

Json to_json(const EpisodeEvent& e) {
  return make_event(EpisodeEvent::kName,
                    Json{{"action", e.action},       {"id", e.id},
                         {"kind", e.kind},           {"parent", opt_json(e.parent)},
                         {"start_tick", e.start_tick}, {"end_tick", opt_json(e.end_tick)},
                         {"outcome", opt_json(e.outcome)}, {"reason", e.reason},
                         {"discarded", e.discarded}, {"units", e.units}});
}

Json to_json(const StoreFaultEvent& e) { return make_event(StoreFaultEvent::kName, Json{{"message", e.message}}); }

Json to_json(const StoreOkEvent&) { return make_event(StoreOkEvent::kName); }

Json to_json(const CameraRecordingEvent& e) {
  return make_event(CameraRecordingEvent::kName, Json{{"state", e.state},
                                                      {"reason", e.reason},
                                                      {"recorded_bytes", e.recorded_bytes},
                                                      {"budget_bytes", e.budget_bytes}});
}

Json to_json(const BatteryEvent& e) {
  return make_event(BatteryEvent::kName, Json{{"level", e.battery.level}, {"previous", e.previous}, {"battery", to_json(e.battery)}});
}

Json to_json(const ServerEvent& e) {
  return std::visit([](const auto& ev) { return to_json(ev); }, e);
}

std::string_view event_name(const ServerEvent& e) noexcept {
  return std::visit([](const auto& ev) { return std::decay_t<decltype(ev)>::kName; }, e);
}

common::Result<ServerEvent> event_from_json(const Json& j) {
  if (auto ty = expect_type(j, "event"); !ty) return std::move(ty).error();
  COMMON_TRY_VAR(name, get_string(j, "event", 64, "event"));
  // Field paths read "mode.previous", "replay_end.played", ...
  const std::string& m = *name;
  if (m == ModeEvent::kName) {
    COMMON_TRY_VAR(mode, get_string(j, "mode", 64, m));
    COMMON_TRY_VAR(previous, get_string(j, "previous", 64, m));
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    return ServerEvent{ModeEvent{std::move(*mode), std::move(*previous), std::move(*reason)}};
  }
  if (m == LeaseEvent::kName) {
    // "operator" is always on the wire, null when nobody holds the lease.
    if (!j.contains("operator")) return missing(m, "operator", "an object or null");
    COMMON_TRY_VAR(op, get_opt_operator(j, "operator", m));
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    return ServerEvent{LeaseEvent{std::move(*op), std::move(*reason)}};
  }
  if (m == LeaseLostEvent::kName) {
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    COMMON_TRY_VAR(by, get_opt_operator(j, "by", m));
    return ServerEvent{LeaseLostEvent{std::move(*reason), std::move(*by)}};
  }
  if (m == FaultEvent::kName) {
    COMMON_TRY_VAR(message, get_text(j, "message", m));
    return ServerEvent{FaultEvent{std::move(*message)}};
  }
  if (m == DeadmanEvent::kName) {
    COMMON_TRY_VAR(t, get_number(j, "t", -kBig, kBig, m));
    return ServerEvent{DeadmanEvent{*t}};
  }
  if (m == ShutdownEvent::kName) {
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    return ServerEvent{ShutdownEvent{std::move(*reason)}};
  }
  if (m == ReplayEndEvent::kName) {
    COMMON_TRY_VAR(session, get_uint(j, "session", kMaxJsonInteger, m));
    COMMON_TRY_VAR(played, get_uint(j, "played", kMaxJsonInteger, m));
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    return ServerEvent{ReplayEndEvent{*session, *played, std::move(*reason)}};
  }
  if (m == StoreFaultEvent::kName) {
    COMMON_TRY_VAR(message, get_text(j, "message", m));
    return ServerEvent{StoreFaultEvent{std::move(*message)}};
  }
  if (m == StoreOkEvent::kName) return ServerEvent{StoreOkEvent{}};
  if (m == CameraRecordingEvent::kName) {
    COMMON_TRY_VAR(state, get_string(j, "state", 16, m));
    COMMON_TRY_VAR(reason, get_string(j, "reason", 16, m));
    COMMON_TRY_VAR(recorded, get_uint(j, "recorded_bytes", kMaxJsonInteger, m));
    COMMON_TRY_VAR(budget, get_uint(j, "budget_bytes", kMaxJsonInteger, m));
    return ServerEvent{CameraRecordingEvent{std::move(*state), std::move(*reason), *recorded, *budget}};
  }
  if (m == EpisodeEvent::kName) {
    EpisodeEvent e;
    COMMON_TRY_VAR(action, get_string(j, "action", 16, m));
    if (*action != "start" && *action != "end") return common::fail(std::string(code::bad_field), "episode.action: '" + *action + "' (start or end)");
    e.action = std::move(*action);
    COMMON_TRY_VAR(head, episode_head_from_json(j, m));
    e.id = head->id;
    e.kind = std::move(head->kind);
    e.parent = head->parent;
    e.start_tick = head->start_tick;
    COMMON_TRY_VAR(end, get_opt_uint(j, "end_tick", m));
    e.end_tick = *end;
    COMMON_TRY_VAR(outcome, get_opt_text(j, "outcome", m));
    e.outcome = std::move(*outcome);
    COMMON_TRY_VAR(reason, get_text(j, "reason", m));
    e.reason = std::move(*reason);
    COMMON_TRY_VAR(discarded, get_bool(j, "discarded", m));
    e.discarded = *discarded;
    COMMON_TRY_VAR(units, get_uint(j, "units", 0xffffffffu, m));
    e.units = static_cast<std::uint32_t>(*units);
    return ServerEvent{std::move(e)};
  }
  if (m == BatteryEvent::kName) {
    COMMON_TRY_VAR(previous, get_string(j, "previous", 16, m));
    COMMON_TRY_VAR(battery, battery_from_json(j, "battery", m));
    return ServerEvent{BatteryEvent{std::move(*battery), std::move(*previous)}};
  }
  return common::fail(std::string(code::unknown_type), "event.event: no event '" + m + "' in PROTOCOL.md section 9");
}

common::Result<ServerEvent> Event::decode_event() const {
  if (name == "error") return common::fail(std::string(code::unknown_type), "an error line is not an event; use decode_error");
  return event_from_json(body);
}

common::Result<ErrorReply> Event::decode_error() const {
  if (name != "error") return common::fail(std::string(code::unknown_type), "event '" + name + "' is not an error line");
  return error_reply_from_json(body);
}

}  // namespace proto
