#include "obms/net/telemetry_encoder.hpp"

#include <cmath>

#include "obms/net/tick_telemetry.hpp"

namespace obms {

using proto::Json;

TickRecord tick_record_of(const Snapshot& snap) noexcept {
  TickRecord r;
  r.tick = snap.tick;
  r.t = snap.t;
  r.mode = snap.mode.view();
  r.safety = snap.safety;
  r.learning = snap.learning;
  r.frame = snap.frame;
  r.pose = snap.pose;
  r.wheel_cmd = snap.wheel_cmd;
  r.operator_cmd = snap.operator_cmd;
  r.learner_out_rad_s = snap.learner_out;
  r.units = snap.units;
  return r;
}

std::optional<proto::BatteryInfo> battery_info_of(const PowerStatus& p) {
  if (p.level == PowerLevel::absent) return std::nullopt;
  proto::BatteryInfo b;
  b.level = to_string(p.level);
  const auto finite = [](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
  if (p.battery.present) {
    b.voltage_v = finite(p.battery.voltage_v);
    b.current_a = finite(p.battery.current_a);
    b.charge = finite(p.battery.charge_fraction);
    if (p.battery.temperature_c) b.temperature_c = finite(*p.battery.temperature_c);
  }
  b.average_current_a = p.average_current_a;
  b.remaining_s = p.remaining_s;
  if (!p.reason_view().empty()) b.reason = std::string(p.reason_view());
  return b;
}

proto::Telemetry telemetry_of(const Snapshot& snap, std::optional<proto::OperatorInfo> operator_info,
                              bool with_session) {
  proto::Telemetry tm = tick_telemetry(tick_record_of(snap));
  // What only the live daemon knows (a stored sample does not keep it).
  if (snap.perturbation) tm.perturb_rad_s = std::array<double, 2>{snap.perturbation->left_rad_s, snap.perturbation->right_rad_s};
  if (snap.wheel_cmd_t) tm.wheel_cmd_t_s = common::to_seconds(*snap.wheel_cmd_t);
  if (!snap.fault.empty()) tm.fault = std::string(snap.fault.view());
  tm.deadman = snap.deadman;
  tm.neutral_required = snap.neutral_required;
  tm.intervention = snap.intervention;
  tm.seq = snap.last_applied_seq;
  tm.operator_info = std::move(operator_info);
  tm.lockstep = snap.lockstep_client != 0;
  tm.has_store = with_session;
  tm.battery = battery_info_of(snap.power);
  if (snap.session_id != 0) tm.session_id = static_cast<std::uint64_t>(snap.session_id);
  if (snap.replay.active) {
    const auto& rp = snap.replay;
    tm.replay = proto::ReplayInfo{static_cast<std::uint64_t>(rp.session), rp.tick, common::to_seconds(rp.t),
                                  std::string(rp.mode.view()), rp.rate, rp.played, rp.samples};
  }
  if (snap.episode.id != 0) {
    const auto& e = snap.episode;
    tm.episode = proto::EpisodeInfo{static_cast<std::uint64_t>(e.id), std::string(to_string(e.kind)),
                                    e.parent != 0 ? std::optional<std::uint64_t>(static_cast<std::uint64_t>(e.parent))
                                                  : std::nullopt,
                                    e.start_tick};
  }
  return tm;
}

std::string encode_telemetry_prefix(const proto::Telemetry& telemetry) {
  Json j = proto::to_json(telemetry);
  j.erase("dropped");
  std::string prefix = j.dump(-1, ' ', false, Json::error_handler_t::replace);
  prefix.pop_back();  // the closing brace; "dropped" is per client
  return prefix;
}

}  // namespace obms
