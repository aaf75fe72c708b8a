#include "obms/net/tick_telemetry.hpp"

#include <algorithm>
#include <numbers>

#include "store/codec.hpp"

namespace obms {

namespace {

// Degrees as the live telemetry has always computed them (h * 180 / pi,
// not h * (180 / pi), which differs in the last bit for some h).
proto::PlanarPose planar(const hal::Pose2D& p) { return {p.x_m, p.y_m, p.heading_rad * 180.0 / std::numbers::pi}; }

std::array<double, 2> pair(const hal::WheelCommand& w) { return {w.left_rad_s, w.right_rad_s}; }

}  // namespace

TickRecord tick_record_of(const store::Sample& s) noexcept {
  TickRecord r;
  r.tick = s.tick;
  r.t = s.frame.t;  // the sample's time is its frame's (SCHEMA.md, samples.t_ns)
  r.mode = store::codec::mode_view(s.mode);
  r.safety = safety_of_state_name(r.mode);
  r.learning = s.learning;
  r.frame = s.frame;
  r.pose = s.pose;
  r.wheel_cmd = s.wheel_cmd;
  r.operator_cmd = s.operator_cmd;
  r.learner_out_rad_s = s.learner_out_rad_s;
  r.units = s.units;
  return r;
}

proto::Telemetry tick_telemetry(const TickRecord& r) {
  proto::Telemetry t;
  t.t_s = common::to_seconds(r.t);
  t.tick = r.tick;
  t.mode = std::string(r.mode);
  t.learning = r.learning;
  const auto n = static_cast<std::ptrdiff_t>(std::min(r.frame.sonar_count, hal::kMaxSonars));
  t.sonar_m.assign(r.frame.sonar_range_m.begin(), r.frame.sonar_range_m.begin() + n);
  t.heading_deg = r.frame.compass_heading_deg;
  t.caster_deg = r.frame.caster_angle_deg;
  t.wheel_cmd_rad_s = pair(r.wheel_cmd);
  t.wheel_meas_rad_s = {r.frame.wheel_speed_rad_s[0], r.frame.wheel_speed_rad_s[1]};
  if (r.operator_cmd) t.operator_cmd_rad_s = pair(*r.operator_cmd);
  t.learner_out_rad_s = r.learner_out_rad_s;
  t.bumpers = r.frame.bumper_bits;
  t.estop = r.frame.estop || r.safety == SafetyState::estop;
  t.units = r.units;
  if (r.pose) t.pose = planar(*r.pose);
  if (r.frame.truth) t.truth = planar(*r.frame.truth);
  return t;
}

}  // namespace obms
