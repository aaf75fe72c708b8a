#include "store/codec.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

namespace store::codec {

namespace {

std::size_t put(char* out, std::string_view s) noexcept {
  std::memcpy(out, s.data(), s.size());
  return s.size();
}

double column_double_or_nan(sqlite3_stmt* s, int col) noexcept {
  // SQLite stores a NaN as NULL; read it back as NaN.
  return sqlite3_column_type(s, col) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN()
                                                    : sqlite3_column_double(s, col);
}

}  // namespace

std::size_t format_array(const double* values, std::size_t n, char* out) noexcept {
  std::size_t len = 0;
  out[len++] = '[';
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) out[len++] = ',';
    const double v = values[i];
    if (std::isnan(v)) {
      len += put(out + len, "null");
    } else if (std::isinf(v)) {
      len += put(out + len, v > 0 ? "1e999" : "-1e999");
    } else {
      // Shortest representation that reads back to the same bits.
      const auto r = std::to_chars(out + len, out + len + 25, v);
      len = static_cast<std::size_t>(r.ptr - out);
    }
  }
  out[len++] = ']';
  return len;
}

common::Result<std::size_t> parse_array(std::string_view text, double* out, std::size_t capacity,
                                        std::string_view field) {
  auto bad = [&](std::string_view why) {
    return common::fail("db_corrupt", "column " + std::string(field) + ": " + std::string(why) + " in \"" +
                                          std::string(text.substr(0, 80)) + "\"");
  };
  auto skip_ws = [&](std::size_t& i) {
    while (i < text.size() && (text[i] == ' ' || text[i] == '\n' || text[i] == '\t' || text[i] == '\r')) ++i;
  };
  std::size_t i = 0;
  skip_ws(i);
  if (i >= text.size() || text[i] != '[') return bad("expected a JSON array");
  ++i;
  skip_ws(i);
  std::size_t n = 0;
  if (i < text.size() && text[i] == ']') return n;
  while (true) {
    skip_ws(i);
    if (n >= capacity) return bad("more than " + std::to_string(capacity) + " values");
    if (text.substr(i, 4) == "null") {
      out[n++] = std::numeric_limits<double>::quiet_NaN();
      i += 4;
    } else if (text.substr(i, 5) == "1e999") {
      out[n++] = std::numeric_limits<double>::infinity();
      i += 5;
    } else if (text.substr(i, 6) == "-1e999") {
      out[n++] = -std::numeric_limits<double>::infinity();
      i += 6;
    } else {
      double v = 0.0;
      const auto r = std::from_chars(text.data() + i, text.data() + text.size(), v);
      if (r.ec != std::errc{}) return bad("expected a number at offset " + std::to_string(i));
      out[n++] = v;
      i = static_cast<std::size_t>(r.ptr - text.data());
    }
    skip_ws(i);
    if (i >= text.size()) return bad("unterminated array");
    if (text[i] == ']') return n;
    if (text[i] != ',') return bad("expected ',' at offset " + std::to_string(i));
    ++i;
  }
}

std::string_view mode_view(const ModeName& mode) noexcept {
  return {mode.data(), strnlen(mode.data(), mode.size())};
}

ModeName make_mode(std::string_view name) noexcept {
  ModeName m{};
  // A NULL mode column reads as an empty view whose data() is null, and
  // memcpy from null is undefined even for 0 bytes (found by fuzz_store).
  if (!name.empty()) std::memcpy(m.data(), name.data(), std::min(name.size(), m.size() - 1));
  return m;
}

int bind_sample(sqlite3_stmt* s, std::int64_t session_id, const Sample& sample, RowText& text) noexcept {
  const hal::SensorFrame& f = sample.frame;
  const std::size_t sonar_n = std::min(f.sonar_count, hal::kMaxSonars);
  const std::size_t extra_n = std::min(f.extra_count, hal::kMaxExtraSensors);
  const std::size_t sonar_len = format_array(f.sonar_range_m.data(), sonar_n, text.sonar);
  const std::size_t extra_len = format_array(f.extra.data(), extra_n, text.extra);
  const std::string_view mode = mode_view(sample.mode);
  int rc = SQLITE_OK;
  auto chk = [&rc](int r) {
    if (rc == SQLITE_OK) rc = r;
  };
  auto opt_double = [&](int idx, bool present, double v) {
    chk(present ? sqlite3_bind_double(s, idx, v) : sqlite3_bind_null(s, idx));
  };
  chk(sqlite3_bind_int64(s, 1, session_id));
  chk(sqlite3_bind_int64(s, 2, static_cast<sqlite3_int64>(sample.tick)));
  chk(sqlite3_bind_int64(s, 3, static_cast<sqlite3_int64>(f.t.count())));
  chk(sqlite3_bind_text(s, 4, mode.data(), static_cast<int>(mode.size()), SQLITE_STATIC));
  chk(sqlite3_bind_int(s, 5, sample.learning ? 1 : 0));
  chk(sqlite3_bind_text(s, 6, text.sonar, static_cast<int>(sonar_len), SQLITE_STATIC));
  chk(sqlite3_bind_double(s, 7, f.compass_heading_deg));
  chk(sqlite3_bind_double(s, 8, f.caster_angle_deg));
  chk(sqlite3_bind_int64(s, 9, f.encoder_ticks[0]));
  chk(sqlite3_bind_int64(s, 10, f.encoder_ticks[1]));
  chk(sqlite3_bind_double(s, 11, f.wheel_speed_rad_s[0]));
  chk(sqlite3_bind_double(s, 12, f.wheel_speed_rad_s[1]));
  chk(sqlite3_bind_int(s, 13, f.bumper_bits));
  chk(sqlite3_bind_int(s, 14, f.estop ? 1 : 0));
  chk(sqlite3_bind_int(s, 15, f.health.motor_board_ok ? 1 : 0));
  chk(sqlite3_bind_int(s, 16, f.health.sensor_board_ok ? 1 : 0));
  chk(sqlite3_bind_int64(s, 17, f.health.bad_frames));
  chk(sqlite3_bind_int64(s, 18, f.health.timeouts));
  chk(sqlite3_bind_text(s, 19, text.extra, static_cast<int>(extra_len), SQLITE_STATIC));
  const bool truth = f.truth.has_value();
  opt_double(20, truth, truth ? f.truth->x_m : 0.0);
  opt_double(21, truth, truth ? f.truth->y_m : 0.0);
  opt_double(22, truth, truth ? f.truth->heading_rad : 0.0);
  const bool op = sample.operator_cmd.has_value();
  opt_double(23, op, op ? sample.operator_cmd->left_rad_s : 0.0);
  opt_double(24, op, op ? sample.operator_cmd->right_rad_s : 0.0);
  chk(sqlite3_bind_double(s, 25, sample.wheel_cmd.left_rad_s));
  chk(sqlite3_bind_double(s, 26, sample.wheel_cmd.right_rad_s));
  const bool learner = sample.learner_out_rad_s.has_value();
  opt_double(27, learner, learner ? (*sample.learner_out_rad_s)[0] : 0.0);
  opt_double(28, learner, learner ? (*sample.learner_out_rad_s)[1] : 0.0);
  chk(sqlite3_bind_int64(s, 29, sample.units));
  // Schema 3 added the odometry; an insert prepared for an older layout (a
  // tool writing a version-1 file) has 29 parameters and stores no pose.
  if (sqlite3_bind_parameter_count(s) >= 32) {
    const bool pose = sample.pose.has_value();
    opt_double(30, pose, pose ? sample.pose->x_m : 0.0);
    opt_double(31, pose, pose ? sample.pose->y_m : 0.0);
    opt_double(32, pose, pose ? sample.pose->heading_rad : 0.0);
  }
  // Schema 4 added the episode a sample belongs to (NULL = none).
  if (sqlite3_bind_parameter_count(s) >= 33) {
    chk(sample.episode != 0 ? sqlite3_bind_int64(s, 33, sample.episode) : sqlite3_bind_null(s, 33));
  }
  // Schema 5 added what the network was taught (NULL = nothing).
  if (sqlite3_bind_parameter_count(s) >= 35) {
    const bool taught = sample.taught_cmd.has_value();
    opt_double(34, taught, taught ? sample.taught_cmd->left_rad_s : 0.0);
    opt_double(35, taught, taught ? sample.taught_cmd->right_rad_s : 0.0);
  }
  // Schema 6 added the battery; a frame without a battery sensor stores
  // present = 0 and NULL readings (not zeros a reader could take for a flat pack).
  if (sqlite3_bind_parameter_count(s) >= 40) {
    const hal::BatteryState& b = f.battery;
    chk(sqlite3_bind_int(s, 36, b.present ? 1 : 0));
    opt_double(37, b.present && !std::isnan(b.voltage_v), b.voltage_v);
    opt_double(38, b.present && !std::isnan(b.current_a), b.current_a);
    opt_double(39, b.present && !std::isnan(b.charge_fraction), b.charge_fraction);
    opt_double(40, b.present && b.temperature_c.has_value() && !std::isnan(*b.temperature_c),
               b.temperature_c.value_or(0.0));
  }
  return rc;
}

std::string sample_columns(int schema_version) {
  std::string cols =
      "tick, t_ns, mode, learning, sonar_m, compass_deg, caster_deg, enc_left_ticks, enc_right_ticks,"
      " wheel_meas_left_rad_s, wheel_meas_right_rad_s, bumper_bits, estop, motor_board_ok, sensor_board_ok,"
      " bad_frames, timeouts, extra, truth_x_m, truth_y_m, truth_heading_rad, op_left_rad_s, op_right_rad_s,"
      " cmd_left_rad_s, cmd_right_rad_s, learner_left_rad_s, learner_right_rad_s, units";
  // Files older than schema 3 have no odometry: read as "no pose".
  cols += schema_version >= 3 ? ", pose_x_m, pose_y_m, pose_heading_rad" : ", NULL, NULL, NULL";
  // Files older than schema 4 have no episodes: read as "no episode".
  cols += schema_version >= 4 ? ", episode_id" : ", NULL";
  // Files older than schema 5 do not say what was taught: read as "nothing
  // recorded" (retrain then learns op_*, as their online learner did).
  cols += schema_version >= 5 ? ", taught_left_rad_s, taught_right_rad_s" : ", NULL, NULL";
  // Files older than schema 6 did not record the battery: read as absent.
  cols += schema_version >= 6
              ? ", battery_present, battery_voltage_v, battery_current_a, battery_charge_fraction, battery_temperature_c"
              : ", NULL, NULL, NULL, NULL, NULL";
  return cols;
}

common::Result<void> read_sample(sqlite3_stmt* s, int c, Sample& out) {
  out = Sample{};
  out.tick = static_cast<std::uint64_t>(sqlite3_column_int64(s, c + 0));
  hal::SensorFrame& f = out.frame;
  f.t = common::Duration(sqlite3_column_int64(s, c + 1));
  const auto* mode = sqlite3_column_text(s, c + 2);
  out.mode = make_mode(mode == nullptr ? std::string_view{}
                                       : std::string_view(reinterpret_cast<const char*>(mode),
                                                          static_cast<std::size_t>(sqlite3_column_bytes(s, c + 2))));
  out.learning = sqlite3_column_int(s, c + 3) != 0;
  auto text_of = [s](int col) {
    const auto* p = sqlite3_column_text(s, col);
    return p == nullptr ? std::string_view{}
                        : std::string_view(reinterpret_cast<const char*>(p),
                                           static_cast<std::size_t>(sqlite3_column_bytes(s, col)));
  };
  auto where = [&out](const common::Error& e) {
    return common::fail(e.code, "sample tick " + std::to_string(out.tick) + ": " + e.message);
  };
  auto sonar_n = parse_array(text_of(c + 4), f.sonar_range_m.data(), hal::kMaxSonars, "sonar_m");
  if (!sonar_n) return where(sonar_n.error());
  f.sonar_count = *sonar_n;
  f.compass_heading_deg = column_double_or_nan(s, c + 5);
  f.caster_angle_deg = column_double_or_nan(s, c + 6);
  f.encoder_ticks[0] = sqlite3_column_int64(s, c + 7);
  f.encoder_ticks[1] = sqlite3_column_int64(s, c + 8);
  f.wheel_speed_rad_s[0] = column_double_or_nan(s, c + 9);
  f.wheel_speed_rad_s[1] = column_double_or_nan(s, c + 10);
  f.bumper_bits = static_cast<std::uint8_t>(sqlite3_column_int(s, c + 11));
  f.estop = sqlite3_column_int(s, c + 12) != 0;
  f.health.motor_board_ok = sqlite3_column_int(s, c + 13) != 0;
  f.health.sensor_board_ok = sqlite3_column_int(s, c + 14) != 0;
  f.health.bad_frames = static_cast<std::uint32_t>(sqlite3_column_int64(s, c + 15));
  f.health.timeouts = static_cast<std::uint32_t>(sqlite3_column_int64(s, c + 16));
  auto extra_n = parse_array(text_of(c + 17), f.extra.data(), hal::kMaxExtraSensors, "extra");
  if (!extra_n) return where(extra_n.error());
  f.extra_count = *extra_n;
  if (sqlite3_column_type(s, c + 18) != SQLITE_NULL || sqlite3_column_type(s, c + 19) != SQLITE_NULL ||
      sqlite3_column_type(s, c + 20) != SQLITE_NULL) {
    f.truth = hal::Pose2D{column_double_or_nan(s, c + 18), column_double_or_nan(s, c + 19),
                          column_double_or_nan(s, c + 20)};
  }
  if (sqlite3_column_type(s, c + 21) != SQLITE_NULL || sqlite3_column_type(s, c + 22) != SQLITE_NULL) {
    out.operator_cmd = hal::WheelCommand{column_double_or_nan(s, c + 21), column_double_or_nan(s, c + 22)};
  }
  out.wheel_cmd = hal::WheelCommand{column_double_or_nan(s, c + 23), column_double_or_nan(s, c + 24)};
  if (sqlite3_column_type(s, c + 25) != SQLITE_NULL || sqlite3_column_type(s, c + 26) != SQLITE_NULL) {
    out.learner_out_rad_s = std::array<double, 2>{column_double_or_nan(s, c + 25), column_double_or_nan(s, c + 26)};
  }
  out.units = static_cast<std::uint32_t>(sqlite3_column_int64(s, c + 27));
  if (sqlite3_column_type(s, c + 28) != SQLITE_NULL || sqlite3_column_type(s, c + 29) != SQLITE_NULL ||
      sqlite3_column_type(s, c + 30) != SQLITE_NULL) {
    out.pose = hal::Pose2D{column_double_or_nan(s, c + 28), column_double_or_nan(s, c + 29),
                           column_double_or_nan(s, c + 30)};
  }
  // A SELECT written before schema 4 may stop at the pose.
  if (sqlite3_column_count(s) > c + 31) out.episode = sqlite3_column_int64(s, c + 31);
  // ... or at the episode (before schema 5).
  if (sqlite3_column_count(s) > c + 33 &&
      (sqlite3_column_type(s, c + 32) != SQLITE_NULL || sqlite3_column_type(s, c + 33) != SQLITE_NULL)) {
    out.taught_cmd = hal::WheelCommand{column_double_or_nan(s, c + 32), column_double_or_nan(s, c + 33)};
  }
  // ... or at the taught command (before schema 6). NULL present = not recorded.
  if (sqlite3_column_count(s) > c + 38 && sqlite3_column_int(s, c + 34) != 0) {
    hal::BatteryState& b = f.battery;
    b.present = true;
    b.voltage_v = column_double_or_nan(s, c + 35);
    b.current_a = column_double_or_nan(s, c + 36);
    b.charge_fraction = column_double_or_nan(s, c + 37);
    if (sqlite3_column_type(s, c + 38) != SQLITE_NULL) b.temperature_c = sqlite3_column_double(s, c + 38);
  }
  return {};
}

}  // namespace store::codec
