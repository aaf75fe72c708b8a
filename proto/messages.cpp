#include "proto/messages.hpp"

#include <cmath>

namespace proto {

namespace {

Json pair_json(const std::array<double, 2>& p) { return Json::array({p[0], p[1]}); }

common::Error field_error(std::string_view msg, std::string_view key, std::string_view what) {
  return common::fail(std::string(code::bad_field), std::string(msg) + "." + std::string(key) + ": " + std::string(what));
}

common::Result<std::array<double, 2>> get_pair(const Json& j, std::string_view key, std::string_view msg) {
  const auto it = j.find(key);
  if (it == j.end()) return common::fail(std::string(code::missing_field), std::string(msg) + "." + std::string(key) + " is required");
  if (!it->is_array() || it->size() != 2 || !it->at(0).is_number() || !it->at(1).is_number()) {
    return field_error(msg, key, "must be [left, right] numbers");
  }
  return std::array<double, 2>{it->at(0).get<double>(), it->at(1).get<double>()};
}

common::Result<std::optional<std::array<double, 2>>> get_opt_pair(const Json& j, std::string_view key,
                                                                  std::string_view msg) {
  if (!has(j, key)) return std::optional<std::array<double, 2>>{};
  auto p = get_pair(j, key, msg);
  if (!p) return std::move(p).error();
  return std::optional<std::array<double, 2>>{*p};
}

}  // namespace

Json to_json(const std::optional<OperatorInfo>& op) {
  if (!op) return nullptr;
  return Json{{"client_id", op->client_id}, {"name", op->name}};
}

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
  j["wheel_meas_rad_s"] = pair_json(t.wheel_meas_rad_s);
  j["operator_cmd_rad_s"] = t.operator_cmd_rad_s ? pair_json(*t.operator_cmd_rad_s) : Json(nullptr);
  j["learner_out_rad_s"] = t.learner_out_rad_s ? pair_json(*t.learner_out_rad_s) : Json(nullptr);
  j["perturb_rad_s"] = t.perturb_rad_s ? pair_json(*t.perturb_rad_s) : Json(nullptr);
  j["bumpers"] = t.bumpers;
  j["estop"] = t.estop;
  j["fault"] = t.fault ? Json(*t.fault) : Json(nullptr);
  j["deadman"] = t.deadman;
  j["neutral_required"] = t.neutral_required;
  j["intervention"] = t.intervention;
  j["seq"] = t.seq ? Json(*t.seq) : Json(nullptr);
  j["units"] = t.units;
  j["operator"] = to_json(t.operator_info);
  j["lockstep"] = t.lockstep;
  if (t.truth) j["truth"] = Json{{"x", t.truth->x_m}, {"y", t.truth->y_m}, {"heading_deg", t.truth->heading_deg}};
  j["dropped"] = t.dropped;
  return j;
}

common::Result<Telemetry> telemetry_from_json(const Json& j) {
  constexpr std::string_view m = "telemetry";
  constexpr double big = 1e300;
  Telemetry t;
#define OBMS_TRY(var, expr)              \
  auto var = (expr);                     \
  if (!var) return std::move(var).error()
  OBMS_TRY(ts, get_number(j, "t", -big, big, m));
  t.t_s = *ts;
  OBMS_TRY(tick, get_uint(j, "tick", kMaxJsonInteger, m));
  t.tick = *tick;
  OBMS_TRY(mode, get_string(j, "mode", 64, m));
  t.mode = *mode;
  OBMS_TRY(learning, get_bool(j, "learning", m));
  t.learning = *learning;
  const auto sonar = j.find("sonar_m");
  if (sonar == j.end() || !sonar->is_array()) return field_error(m, "sonar_m", "must be an array of numbers");
  for (const auto& v : *sonar) {
    if (!v.is_number()) return field_error(m, "sonar_m", "must be an array of numbers");
    t.sonar_m.push_back(v.get<double>());
  }
  OBMS_TRY(heading, get_number(j, "heading_deg", -big, big, m));
  t.heading_deg = *heading;
  if (has(j, "caster_deg")) {
    OBMS_TRY(caster, get_number(j, "caster_deg", -big, big, m));
    t.caster_deg = *caster;
  }
  OBMS_TRY(cmd, get_pair(j, "wheel_cmd_rad_s", m));
  t.wheel_cmd_rad_s = *cmd;
  OBMS_TRY(meas, get_pair(j, "wheel_meas_rad_s", m));
  t.wheel_meas_rad_s = *meas;
  OBMS_TRY(op_cmd, get_opt_pair(j, "operator_cmd_rad_s", m));
  t.operator_cmd_rad_s = *op_cmd;
  OBMS_TRY(lo, get_opt_pair(j, "learner_out_rad_s", m));
  t.learner_out_rad_s = *lo;
  OBMS_TRY(pert, get_opt_pair(j, "perturb_rad_s", m));
  t.perturb_rad_s = *pert;
  OBMS_TRY(bumpers, get_uint(j, "bumpers", 0xffffffffu, m));
  t.bumpers = static_cast<std::uint32_t>(*bumpers);
  OBMS_TRY(estop, get_bool(j, "estop", m));
  t.estop = *estop;
  if (has(j, "fault")) {
    if (!j.at("fault").is_string()) return field_error(m, "fault", "must be a string or null");
    t.fault = j.at("fault").get<std::string>();
  }
  OBMS_TRY(deadman, get_bool(j, "deadman", m));
  t.deadman = *deadman;
  OBMS_TRY(neutral, get_bool(j, "neutral_required", m));
  t.neutral_required = *neutral;
  if (has(j, "intervention")) {
    OBMS_TRY(iv, get_bool(j, "intervention", m));
    t.intervention = *iv;
  }
  if (has(j, "seq")) {
    OBMS_TRY(seq, get_uint(j, "seq", kMaxJsonInteger, m));
    t.seq = *seq;
  }
  OBMS_TRY(units, get_uint(j, "units", 0xffffffffu, m));
  t.units = static_cast<std::uint32_t>(*units);
  if (has(j, "operator")) {
    const Json& op = j.at("operator");
    if (!op.is_object()) return field_error(m, "operator", "must be an object or null");
    OBMS_TRY(cid, get_uint(op, "client_id", kMaxJsonInteger, "telemetry.operator"));
    OBMS_TRY(name, get_string(op, "name", 256, "telemetry.operator"));
    t.operator_info = OperatorInfo{*cid, *name};
  }
  if (has(j, "lockstep")) {
    OBMS_TRY(ls, get_bool(j, "lockstep", m));
    t.lockstep = *ls;
  }
  if (has(j, "truth")) {
    const Json& tr = j.at("truth");
    if (!tr.is_object()) return field_error(m, "truth", "must be an object");
    OBMS_TRY(x, get_number(tr, "x", -big, big, "telemetry.truth"));
    OBMS_TRY(y, get_number(tr, "y", -big, big, "telemetry.truth"));
    OBMS_TRY(h, get_number(tr, "heading_deg", -big, big, "telemetry.truth"));
    t.truth = TruthPose{*x, *y, *h};
  }
  if (has(j, "dropped")) {
    OBMS_TRY(d, get_uint(j, "dropped", kMaxJsonInteger, m));
    t.dropped = *d;
  }
#undef OBMS_TRY
  return t;
}

common::Result<Welcome> welcome_from_json(const Json& j) {
  constexpr std::string_view m = "welcome";
  Welcome w;
  auto version = get_uint(j, "version", 1000, m);
  if (!version) return std::move(version).error();
  w.version = static_cast<std::int64_t>(*version);
  auto cid = get_uint(j, "client_id", kMaxJsonInteger, m);
  if (!cid) return std::move(cid).error();
  w.client_id = *cid;
  auto role = get_string(j, "role", 16, m);
  if (!role) return std::move(role).error();
  const auto r = parse_role(*role);
  if (!r) return field_error(m, "role", "unknown role " + *role);
  w.role = *r;
  if (has(j, "server") && j.at("server").is_string()) w.server = j.at("server").get<std::string>();
  if (has(j, "lease") && j.at("lease").is_boolean()) w.lease = j.at("lease").get<bool>();
  auto rate = get_number(j, "control_rate_hz", 0.0, 1e6, m);
  if (!rate) return std::move(rate).error();
  w.control_rate_hz = *rate;
  if (has(j, "clock") && j.at("clock").is_string()) w.clock = j.at("clock").get<std::string>();
  if (has(j, "hal") && j.at("hal").is_string()) w.hal = j.at("hal").get<std::string>();
  if (has(j, "simulated") && j.at("simulated").is_boolean()) w.simulated = j.at("simulated").get<bool>();
  if (has(j, "deadman_s") && j.at("deadman_s").is_number()) w.deadman_s = j.at("deadman_s").get<double>();
  if (has(j, "robot") && j.at("robot").is_object()) {
    const Json& rb = j.at("robot");
    if (has(rb, "sonar_count") && rb.at("sonar_count").is_number_unsigned()) w.sonar_count = rb.at("sonar_count").get<std::size_t>();
    if (has(rb, "wheel_radius_m") && rb.at("wheel_radius_m").is_number()) w.wheel_radius_m = rb.at("wheel_radius_m").get<double>();
    if (has(rb, "wheel_base_m") && rb.at("wheel_base_m").is_number()) w.wheel_base_m = rb.at("wheel_base_m").get<double>();
  }
  if (has(j, "limits") && j.at("limits").is_object() && has(j.at("limits"), "max_wheel_speed_rad_s") &&
      j.at("limits")["max_wheel_speed_rad_s"].is_number()) {
    w.max_wheel_speed_rad_s = j.at("limits")["max_wheel_speed_rad_s"].get<double>();
  }
  w.raw = j;
  return w;
}

}  // namespace proto
