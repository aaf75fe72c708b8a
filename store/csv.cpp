#include "store/csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "store/codec.hpp"
#include "store/reader.hpp"

namespace store {

namespace {

void put_double(std::ostream& out, double v) {
  if (std::isnan(v)) return;  // empty cell
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.write(buf, r.ptr - buf);
}

void put_text(std::ostream& out, const std::string& s) {
  out << '"';
  for (const char c : s) {
    if (c == '"') out << '"';
    out << c;
  }
  out << '"';
}

}  // namespace

common::Result<std::uint64_t> export_episodes_csv(const std::string& path, SessionId id, std::ostream& out) {
  auto reader = Reader::open(path);
  if (!reader) return std::move(reader).error();
  auto info = reader->session(id);
  if (!info) return std::move(info).error();
  auto rows = reader->episodes(id);
  if (!rows) return std::move(rows).error();
  out << "id,session_id,kind,parent_id,operator,start_utc,end_utc,start_tick,end_tick,start_t_ns,end_t_ns,"
         "start_x_m,start_y_m,start_heading_rad,units_start,units_end,outcome,reason,note,discarded\n";
  for (const auto& e : *rows) {
    out << e.id << ',' << id << ',';
    put_text(out, e.kind);
    out << ',';
    if (e.parent_id) out << *e.parent_id;
    out << ',';
    put_text(out, e.operator_name);
    out << ',';
    put_text(out, e.start_utc);
    out << ',';
    if (e.end_utc) put_text(out, *e.end_utc);
    out << ',' << e.start_tick << ',';
    if (e.end_tick) out << *e.end_tick;
    out << ',' << e.start_t.count() << ',';
    if (e.end_t) out << e.end_t->count();
    out << ',';
    if (e.start_pose) {
      put_double(out, e.start_pose->x_m);
      out << ',';
      put_double(out, e.start_pose->y_m);
      out << ',';
      put_double(out, e.start_pose->heading_rad);
    } else {
      out << ",,";
    }
    out << ',' << e.units_start << ',';
    if (e.units_end) out << *e.units_end;
    out << ',';
    put_text(out, e.outcome);
    out << ',';
    put_text(out, e.reason);
    out << ',';
    put_text(out, e.note);
    out << ',' << (e.discarded ? 1 : 0) << '\n';
  }
  return static_cast<std::uint64_t>(rows->size());
}

common::Result<std::uint64_t> export_csv(const std::string& path, SessionId id, std::ostream& out) {
  auto reader = Reader::open(path);
  if (!reader) return std::move(reader).error();
  auto info = reader->session(id);
  if (!info) return std::move(info).error();
  // First pass: the widest sonar / extra arrays decide the columns.
  std::size_t sonars = 0;
  std::size_t extras = 0;
  {
    auto cursor = reader->samples(id);
    if (!cursor) return std::move(cursor).error();
    COMMON_TRY(cursor->for_each([&](const Sample& s) {
      sonars = std::max(sonars, s.frame.sonar_count);
      extras = std::max(extras, s.frame.extra_count);
    }));
  }
  out << "session,tick,t_s [s],mode,learning";
  for (std::size_t i = 0; i < sonars; ++i) out << ",sonar_" << i << " [m]";
  out << ",compass [deg],caster [deg],enc_left [ticks],enc_right [ticks],wheel_meas_left [rad/s],"
         "wheel_meas_right [rad/s],bumper_bits,estop,motor_board_ok,sensor_board_ok,bad_frames,timeouts";
  for (std::size_t i = 0; i < extras; ++i) out << ",extra_" << i;
  out << ",truth_x [m],truth_y [m],truth_heading [rad],op_left [rad/s],op_right [rad/s],cmd_left [rad/s],"
         "cmd_right [rad/s],learner_left [rad/s],learner_right [rad/s],units,pose_x [m],pose_y [m],"
         "pose_heading [rad],taught_left [rad/s],taught_right [rad/s],battery_present,battery_voltage [V],"
         "battery_current [A],battery_charge [1],battery_temperature [degC]\n";
  auto cursor = reader->samples(id);
  if (!cursor) return std::move(cursor).error();
  std::uint64_t rows = 0;
  COMMON_TRY(cursor->for_each([&](const Sample& s) {
    const hal::SensorFrame& f = s.frame;
    out << id << ',' << s.tick << ',';
    put_double(out, common::to_seconds(f.t));
    // Mode names are identifiers (no commas or quotes), written as they are.
    out << ',' << codec::mode_view(s.mode) << ',' << (s.learning ? 1 : 0);
    for (std::size_t i = 0; i < sonars; ++i) {
      out << ',';
      if (i < f.sonar_count) put_double(out, f.sonar_range_m[i]);
    }
    out << ',';
    put_double(out, f.compass_heading_deg);
    out << ',';
    put_double(out, f.caster_angle_deg);
    out << ',' << f.encoder_ticks[0] << ',' << f.encoder_ticks[1] << ',';
    put_double(out, f.wheel_speed_rad_s[0]);
    out << ',';
    put_double(out, f.wheel_speed_rad_s[1]);
    out << ',' << static_cast<unsigned>(f.bumper_bits) << ',' << (f.estop ? 1 : 0) << ','
        << (f.health.motor_board_ok ? 1 : 0) << ',' << (f.health.sensor_board_ok ? 1 : 0) << ','
        << f.health.bad_frames << ',' << f.health.timeouts;
    for (std::size_t i = 0; i < extras; ++i) {
      out << ',';
      if (i < f.extra_count) put_double(out, f.extra[i]);
    }
    auto opt = [&out](bool present, double v) {
      out << ',';
      if (present) put_double(out, v);
    };
    opt(f.truth.has_value(), f.truth ? f.truth->x_m : 0.0);
    opt(f.truth.has_value(), f.truth ? f.truth->y_m : 0.0);
    opt(f.truth.has_value(), f.truth ? f.truth->heading_rad : 0.0);
    opt(s.operator_cmd.has_value(), s.operator_cmd ? s.operator_cmd->left_rad_s : 0.0);
    opt(s.operator_cmd.has_value(), s.operator_cmd ? s.operator_cmd->right_rad_s : 0.0);
    opt(true, s.wheel_cmd.left_rad_s);
    opt(true, s.wheel_cmd.right_rad_s);
    opt(s.learner_out_rad_s.has_value(), s.learner_out_rad_s ? (*s.learner_out_rad_s)[0] : 0.0);
    opt(s.learner_out_rad_s.has_value(), s.learner_out_rad_s ? (*s.learner_out_rad_s)[1] : 0.0);
    out << ',' << s.units;
    opt(s.pose.has_value(), s.pose ? s.pose->x_m : 0.0);
    opt(s.pose.has_value(), s.pose ? s.pose->y_m : 0.0);
    opt(s.pose.has_value(), s.pose ? s.pose->heading_rad : 0.0);
    opt(s.taught_cmd.has_value(), s.taught_cmd ? s.taught_cmd->left_rad_s : 0.0);
    opt(s.taught_cmd.has_value(), s.taught_cmd ? s.taught_cmd->right_rad_s : 0.0);
    // The battery (schema 6): present 0/1, readings empty when absent or unknown.
    const hal::BatteryState& b = f.battery;
    out << ',' << (b.present ? 1 : 0);
    opt(b.present, b.voltage_v);
    opt(b.present, b.current_a);
    opt(b.present, b.charge_fraction);
    opt(b.present && b.temperature_c.has_value(), b.temperature_c.value_or(0.0));
    out << '\n';
    ++rows;
  }));
  if (!out) return common::fail("io", "cannot write the CSV output (disk full or closed pipe?)");
  return rows;
}

}  // namespace store
