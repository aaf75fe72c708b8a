// libFuzzer target for the store's replay decoding. The input is text:
//
//   one line per column of codec::sample_columns(), in order (missing lines
//   are NULL), each a type letter and the value as SQLite would hold it:
//     i<int64>   r<double>   t<text>   x<hex bytes> (a blob)   n (NULL)
//   then, optionally, a line "@robot" and the rest of the input: the
//   sessions.robot_json text.
//
// SQLite keeps any type in any column of a damaged (or hand-edited) file, so
// the values are bound straight into "SELECT ?1, ..., ?39" and decoded with
// codec::read_sample as SampleCursor would. Oracles (abort on violation):
//  - a row that cannot be decoded fails with "db_corrupt", naming the tick;
//  - a decoded sample, stored with codec::bind_sample into a real samples
//    table (schema::create_or_migrate) and read back, is the same sample
//    (NaN matching NaN): what a replay yields is what was recorded;
//  - a robot_json is either refused with "bad_robot_json" or decodes to a
//    description that robot_to_json writes and robot_from_json reads back
//    unchanged, with no more sonars or extra sensors than a SensorFrame holds.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "store/codec.hpp"
#include "store/robot_json.hpp"
#include "store/schema.hpp"
#include "store/sqlite.hpp"
#include "tools/fuzz_common/fuzz_check.hpp"

namespace {

using fuzz::require;
constexpr int kColumns = 39;  // schema 6: ... episode_id, taught_left/right_rad_s, battery_present ... battery_temperature_c

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

bool same_sample(const store::Sample& a, const store::Sample& b) {
  const auto& f = a.frame;
  const auto& g = b.frame;
  bool ok = a.tick == b.tick && store::codec::mode_view(a.mode) == store::codec::mode_view(b.mode) &&
            a.learning == b.learning && a.units == b.units && f.t == g.t && f.sonar_count == g.sonar_count &&
            f.extra_count == g.extra_count && same(f.compass_heading_deg, g.compass_heading_deg) &&
            same(f.caster_angle_deg, g.caster_angle_deg) && f.encoder_ticks == g.encoder_ticks &&
            same(f.wheel_speed_rad_s[0], g.wheel_speed_rad_s[0]) && same(f.wheel_speed_rad_s[1], g.wheel_speed_rad_s[1]) &&
            f.bumper_bits == g.bumper_bits && f.estop == g.estop &&
            f.health.motor_board_ok == g.health.motor_board_ok && f.health.sensor_board_ok == g.health.sensor_board_ok &&
            f.health.bad_frames == g.health.bad_frames && f.health.timeouts == g.health.timeouts &&
            same(a.wheel_cmd.left_rad_s, b.wheel_cmd.left_rad_s) && same(a.wheel_cmd.right_rad_s, b.wheel_cmd.right_rad_s) &&
            f.truth.has_value() == g.truth.has_value() && a.operator_cmd.has_value() == b.operator_cmd.has_value() &&
            a.learner_out_rad_s.has_value() == b.learner_out_rad_s.has_value() && a.pose.has_value() == b.pose.has_value() &&
            a.episode == b.episode && a.taught_cmd.has_value() == b.taught_cmd.has_value() &&
            f.battery.present == g.battery.present && f.battery.temperature_c.has_value() == g.battery.temperature_c.has_value();
  if (!ok) return false;
  for (std::size_t i = 0; i < f.sonar_count && i < f.sonar_range_m.size(); ++i)
    ok = ok && same(f.sonar_range_m[i], g.sonar_range_m[i]);
  for (std::size_t i = 0; i < f.extra_count && i < f.extra.size(); ++i) ok = ok && same(f.extra[i], g.extra[i]);
  if (f.truth) {
    ok = ok && same(f.truth->x_m, g.truth->x_m) && same(f.truth->y_m, g.truth->y_m) &&
         same(f.truth->heading_rad, g.truth->heading_rad);
  }
  if (a.pose) {
    ok = ok && same(a.pose->x_m, b.pose->x_m) && same(a.pose->y_m, b.pose->y_m) &&
         same(a.pose->heading_rad, b.pose->heading_rad);
  }
  if (a.operator_cmd) {
    ok = ok && same(a.operator_cmd->left_rad_s, b.operator_cmd->left_rad_s) &&
         same(a.operator_cmd->right_rad_s, b.operator_cmd->right_rad_s);
  }
  if (a.taught_cmd) {
    ok = ok && same(a.taught_cmd->left_rad_s, b.taught_cmd->left_rad_s) &&
         same(a.taught_cmd->right_rad_s, b.taught_cmd->right_rad_s);
  }
  if (f.battery.present) {
    ok = ok && same(f.battery.voltage_v, g.battery.voltage_v) && same(f.battery.current_a, g.battery.current_a) &&
         same(f.battery.charge_fraction, g.battery.charge_fraction);
    if (f.battery.temperature_c) ok = ok && same(*f.battery.temperature_c, *g.battery.temperature_c);
  }
  if (a.learner_out_rad_s) ok = ok && same((*a.learner_out_rad_s)[0], (*b.learner_out_rad_s)[0]) &&
                                same((*a.learner_out_rad_s)[1], (*b.learner_out_rad_s)[1]);
  return ok;
}

// The one database and statements, made once: a fresh schema per input would
// cost more than the decoding under test.
struct Db {
  store::sql::Connection conn;
  store::sql::StmtHandle select_params;  // SELECT ?1, ..., ?39
  store::sql::StmtHandle insert;         // schema::kInsertSampleSql
  store::sql::StmtHandle select_row;     // SELECT sample_columns() FROM samples
  store::sql::StmtHandle clear;          // DELETE FROM samples

  static Db make() {
    auto c = store::sql::Connection::open(":memory:", store::sql::OpenMode::read_write_create, 0);
    require(static_cast<bool>(c), "in-memory database opens");
    require(static_cast<bool>(store::schema::create_or_migrate(*c)), "schema created");
    require(static_cast<bool>(c->exec("INSERT INTO sessions (id, start_utc, start_t_ns) VALUES (1, '', 0)", "session")),
            "session row");
    std::string params = "SELECT ?1";
    for (int i = 2; i <= kColumns; ++i) params += ", ?" + std::to_string(i);
    auto p = c->prepare(params);
    auto ins = c->prepare(store::schema::kInsertSampleSql);
    auto sel = c->prepare("SELECT " + store::codec::sample_columns(store::schema::kCurrentVersion) + " FROM samples");
    auto del = c->prepare("DELETE FROM samples");
    require(p && ins && sel && del, "statements prepare");
    return Db{std::move(c).value(), std::move(p).value(), std::move(ins).value(), std::move(sel).value(),
              std::move(del).value()};
  }
};

Db& db() {
  static Db d = Db::make();
  return d;
}

int hex(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Binds one "<type><value>" line to parameter `idx`; texts and blobs are
// copied (SQLITE_TRANSIENT) since `line` is a view into the input.
void bind_value(sqlite3_stmt* s, int idx, std::string_view line) {
  if (line.empty()) return (void)sqlite3_bind_null(s, idx);
  const std::string_view v = line.substr(1);
  switch (line[0]) {
    case 'i': {
      std::int64_t n = 0;
      std::from_chars(v.data(), v.data() + v.size(), n);
      sqlite3_bind_int64(s, idx, n);
      return;
    }
    case 'r': {
      double d = 0.0;
      std::from_chars(v.data(), v.data() + v.size(), d);
      sqlite3_bind_double(s, idx, d);
      return;
    }
    case 't':
      sqlite3_bind_text(s, idx, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
      return;
    case 'x': {
      std::vector<unsigned char> bytes;
      for (std::size_t i = 0; i + 1 < v.size(); i += 2) {
        const int hi = hex(v[i]);
        const int lo = hex(v[i + 1]);
        if (hi < 0 || lo < 0) break;
        bytes.push_back(static_cast<unsigned char>(hi * 16 + lo));
      }
      sqlite3_bind_blob(s, idx, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
      return;
    }
    default:
      sqlite3_bind_null(s, idx);
  }
}

void check_row(std::string_view rows) {
  Db& d = db();
  sqlite3_stmt* p = d.select_params.get();
  sqlite3_reset(p);
  sqlite3_clear_bindings(p);
  int idx = 1;
  while (!rows.empty() && idx <= kColumns) {
    const std::size_t nl = rows.find('\n');
    bind_value(p, idx++, rows.substr(0, nl));
    rows = nl == std::string_view::npos ? std::string_view{} : rows.substr(nl + 1);
  }
  require(sqlite3_step(p) == SQLITE_ROW, "the parameter select yields its row");
  store::Sample first;
  auto r = store::codec::read_sample(p, 0, first);
  sqlite3_reset(p);
  if (!r) {
    require(r.error().code == "db_corrupt", "an undecodable row is db_corrupt");
    require(r.error().message.rfind("sample tick ", 0) == 0, "the error names the sample's tick");
    return;
  }
  require(first.frame.sonar_count <= hal::kMaxSonars && first.frame.extra_count <= hal::kMaxExtraSensors,
          "array counts fit the frame");

  // Stored and read back as the Store and a replay do.
  sqlite3_stmt* ins = d.insert.get();
  sqlite3_reset(ins);
  store::codec::RowText text{};
  require(store::codec::bind_sample(ins, 1, first, text) == SQLITE_OK, "a decoded sample binds");
  const int rc = sqlite3_step(ins);
  if (rc != SQLITE_DONE) std::fprintf(stderr, "insert: %s\n", sqlite3_errmsg(d.conn.get()));
  require(rc == SQLITE_DONE, "a decoded sample can be stored");
  sqlite3_reset(ins);
  sqlite3_stmt* sel = d.select_row.get();
  sqlite3_reset(sel);
  require(sqlite3_step(sel) == SQLITE_ROW, "the stored sample reads back");
  store::Sample second;
  auto again = store::codec::read_sample(sel, 0, second);
  sqlite3_reset(sel);
  sqlite3_reset(d.clear.get());
  require(sqlite3_step(d.clear.get()) == SQLITE_DONE, "samples cleared");
  if (!again) std::fprintf(stderr, "re-read: %s\n", again.error().message.c_str());
  require(static_cast<bool>(again), "a stored sample decodes");
  require(same_sample(first, second), "a sample survives store -> replay unchanged");
}

bool same_robot(const hal::RobotDescription& a, const hal::RobotDescription& b) {
  bool ok = a.mass_kg == b.mass_kg && a.body_radius_m == b.body_radius_m && a.wheel_radius_m == b.wheel_radius_m &&
            a.wheel_base_m == b.wheel_base_m && a.max_wheel_speed_rad_s == b.max_wheel_speed_rad_s &&
            a.encoder_ticks_per_rev == b.encoder_ticks_per_rev && a.sonar_ping_interval_s == b.sonar_ping_interval_s &&
            a.has_compass == b.has_compass && a.has_caster_sensor == b.has_caster_sensor &&
            a.sonars.size() == b.sonars.size() && a.extra_sensors.size() == b.extra_sensors.size();
  for (std::size_t i = 0; ok && i < a.sonars.size(); ++i) {
    ok = a.sonars[i].angle_deg == b.sonars[i].angle_deg && a.sonars[i].half_angle_deg == b.sonars[i].half_angle_deg &&
         a.sonars[i].min_range_m == b.sonars[i].min_range_m && a.sonars[i].max_range_m == b.sonars[i].max_range_m;
  }
  for (std::size_t i = 0; ok && i < a.extra_sensors.size(); ++i) {
    ok = a.extra_sensors[i].name == b.extra_sensors[i].name && a.extra_sensors[i].unit == b.extra_sensors[i].unit;
  }
  return ok;
}

void check_robot(std::string_view text) {
  auto robot = store::robot_from_json(std::string(text));
  if (!robot) {
    require(robot.error().code == "bad_robot_json", "a bad robot_json is bad_robot_json");
    return;
  }
  require(robot->sonars.size() <= hal::kMaxSonars, "no more sonars than a frame holds");
  require(robot->extra_sensors.size() <= hal::kMaxExtraSensors, "no more extra sensors than a frame holds");
  auto again = store::robot_from_json(store::robot_to_json(*robot));
  require(static_cast<bool>(again), "a written robot_json reads back");
  require(same_robot(*robot, *again), "a robot description survives a round trip");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  constexpr std::string_view kRobot = "@robot\n";
  std::string_view rows = input;
  std::string_view robot;
  bool has_robot = false;
  if (input.rfind(kRobot, 0) == 0) {
    rows = {};
    robot = input.substr(kRobot.size());
    has_robot = true;
  } else if (const auto at = input.find("\n@robot\n"); at != std::string_view::npos) {
    rows = input.substr(0, at);
    robot = input.substr(at + 1 + kRobot.size());
    has_robot = true;
  }
  check_row(rows);
  if (has_robot) check_robot(robot);
  return 0;
}
