#include "obms/net/telemetry_encoder.hpp"

#include <algorithm>
#include <cmath>

namespace obms {

using proto::Json;

proto::Telemetry telemetry_of(const Snapshot& snap, std::optional<proto::OperatorInfo> operator_info,
                              bool with_session) {
  proto::Telemetry tm;
  tm.t_s = common::to_seconds(snap.t);
  tm.tick = snap.tick;
  tm.mode = std::string(snap.mode.view());
  tm.learning = snap.learning;
  const auto n = static_cast<std::ptrdiff_t>(std::min(snap.frame.sonar_count, hal::kMaxSonars));
  tm.sonar_m.assign(snap.frame.sonar_range_m.begin(), snap.frame.sonar_range_m.begin() + n);
  tm.heading_deg = snap.frame.compass_heading_deg;
  tm.caster_deg = snap.frame.caster_angle_deg;
  tm.wheel_cmd_rad_s = {snap.wheel_cmd.left_rad_s, snap.wheel_cmd.right_rad_s};
  tm.wheel_meas_rad_s = {snap.frame.wheel_speed_rad_s[0], snap.frame.wheel_speed_rad_s[1]};
  if (snap.operator_cmd) tm.operator_cmd_rad_s = std::array<double, 2>{snap.operator_cmd->left_rad_s, snap.operator_cmd->right_rad_s};
  tm.learner_out_rad_s = snap.learner_out;
  if (snap.perturbation) tm.perturb_rad_s = std::array<double, 2>{snap.perturbation->left_rad_s, snap.perturbation->right_rad_s};
  tm.bumpers = snap.frame.bumper_bits;
  tm.estop = snap.frame.estop || snap.safety == SafetyState::estop;
  if (!snap.fault.empty()) tm.fault = std::string(snap.fault.view());
  tm.deadman = snap.deadman;
  tm.neutral_required = snap.neutral_required;
  tm.intervention = snap.intervention;
  tm.seq = snap.last_applied_seq;
  tm.units = snap.units;
  tm.operator_info = std::move(operator_info);
  tm.lockstep = snap.lockstep_client != 0;
  if (snap.pose) tm.pose = proto::PlanarPose{snap.pose->x_m, snap.pose->y_m, snap.pose->heading_rad * 180.0 / M_PI};
  if (snap.frame.truth) {
    tm.truth = proto::PlanarPose{snap.frame.truth->x_m, snap.frame.truth->y_m, snap.frame.truth->heading_rad * 180.0 / M_PI};
  }
  tm.has_store = with_session;
  if (snap.session_id != 0) tm.session_id = static_cast<std::uint64_t>(snap.session_id);
  if (snap.replay.active) {
    const auto& rp = snap.replay;
    tm.replay = proto::ReplayInfo{static_cast<std::uint64_t>(rp.session), rp.tick, common::to_seconds(rp.t),
                                  std::string(rp.mode.view()), rp.rate, rp.played, rp.samples};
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
