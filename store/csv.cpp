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

}  // namespace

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
         "pose_heading [rad]\n";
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
    out << '\n';
    ++rows;
  }));
  if (!out) return common::fail("io", "cannot write the CSV output (disk full or closed pipe?)");
  return rows;
}

}  // namespace store
