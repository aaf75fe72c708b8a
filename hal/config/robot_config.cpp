#include "hal/config/robot_config.hpp"

#include <cmath>
#include <initializer_list>
#include <limits>

#include "hal/sim/sim_robot.hpp"

namespace hal::config {

namespace {

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

// Reads keys of one table, remembering which were seen so leftovers can be
// reported as unknown.
class Reader {
 public:
  Reader(const toml::table& t, std::string_view source, std::string prefix)
      : t_(t), source_(source), prefix_(std::move(prefix)) {}

  common::Error bad(std::string_view key, const std::string& what) const {
    return common::fail("bad_config", std::string(source_) + ": " + field(key) + ": " + what);
  }
  std::string field(std::string_view key) const { return prefix_ + "." + std::string(key); }

  common::Result<void> number(std::string_view key, double& out) {
    const toml::node* n = find(key);
    if (!n) return {};
    if (!n->is_number()) return bad(key, "expected a number, got " + type_name(*n));
    const double v = n->value<double>().value_or(std::numeric_limits<double>::quiet_NaN());
    if (!std::isfinite(v)) return bad(key, "number is not finite");
    out = v;
    return {};
  }
  template <class Int>
  common::Result<void> integer(std::string_view key, Int& out, std::int64_t lo, std::int64_t hi) {
    const toml::node* n = find(key);
    if (!n) return {};
    if (!n->is_integer()) return bad(key, "expected an integer, got " + type_name(*n));
    const std::int64_t v = n->value<std::int64_t>().value_or(0);
    if (v < lo || v > hi)
      return bad(key, "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                          std::to_string(v));
    out = static_cast<Int>(v);
    return {};
  }
  common::Result<void> boolean(std::string_view key, bool& out) {
    const toml::node* n = find(key);
    if (!n) return {};
    if (!n->is_boolean()) return bad(key, "expected true or false, got " + type_name(*n));
    out = n->value<bool>().value_or(out);
    return {};
  }
  common::Result<void> string(std::string_view key, std::string& out) {
    const toml::node* n = find(key);
    if (!n) return {};
    if (!n->is_string()) return bad(key, "expected a string, got " + type_name(*n));
    out = n->value<std::string>().value_or("");
    return {};
  }
  /// The node under `key` (marked as seen), or null.
  const toml::node* find(std::string_view key) {
    seen_.emplace_back(key);
    return t_.get(key);
  }
  /// The first key never asked for, as an error.
  common::Result<void> no_unknown_keys() const {
    for (const auto& [k, v] : t_) {
      bool known = false;
      for (const auto& s : seen_) known = known || s == k.str();
      if (!known) return bad(k.str(), "unknown key");
    }
    return {};
  }

 private:
  const toml::table& t_;
  std::string_view source_;
  std::string prefix_;
  std::vector<std::string> seen_;
};

// Returns the error of a failed step. OBMS_TRY_IN is the same for use
// inside a lambda passed to OBMS_TRY (distinct names avoid -Wshadow).
#define OBMS_TRY(expr)                                       \
  do {                                                       \
    if (auto r_ = (expr); !r_) return std::move(r_).error(); \
  } while (false)
#define OBMS_TRY_IN(expr)                                    \
  do {                                                       \
    if (auto e_ = (expr); !e_) return std::move(e_).error(); \
  } while (false)

// Maps sim::validate's field names ("robot.x", "sim.x") onto the caller's
// prefixes and source file.
common::Error checked(const common::Error& e, std::string_view source, std::string_view robot_prefix,
                      std::string_view sim_prefix) {
  std::string msg = e.message;
  if (msg.rfind("robot.", 0) == 0) msg = std::string(robot_prefix) + msg.substr(5);
  else if (msg.rfind("sim.", 0) == 0) msg = std::string(sim_prefix) + msg.substr(3);
  return common::fail("bad_config", std::string(source) + ": " + msg);
}

}  // namespace

common::Result<RobotDescription> parse_robot(const toml::table& table, std::string_view source,
                                             std::string_view prefix) {
  RobotDescription d;
  Reader r(table, source, std::string(prefix));
  OBMS_TRY(r.number("mass_kg", d.mass_kg));
  OBMS_TRY(r.number("body_radius_m", d.body_radius_m));
  OBMS_TRY(r.number("wheel_radius_m", d.wheel_radius_m));
  OBMS_TRY(r.number("wheel_base_m", d.wheel_base_m));
  OBMS_TRY(r.number("max_wheel_speed_rad_s", d.max_wheel_speed_rad_s));
  OBMS_TRY(r.integer("encoder_ticks_per_rev", d.encoder_ticks_per_rev, 1, 1 << 30));
  OBMS_TRY(r.number("sonar_ping_interval_s", d.sonar_ping_interval_s));
  OBMS_TRY(r.boolean("has_compass", d.has_compass));
  OBMS_TRY(r.boolean("has_caster_sensor", d.has_caster_sensor));

  // Shared cone parameters for the sonar_angles_deg form.
  SonarSpec shared;
  OBMS_TRY(r.number("sonar_half_angle_deg", shared.half_angle_deg));
  OBMS_TRY(r.number("sonar_min_range_m", shared.min_range_m));
  OBMS_TRY(r.number("sonar_max_range_m", shared.max_range_m));
  const toml::node* angles = r.find("sonar_angles_deg");
  const toml::node* tables = r.find("sonars");
  if (angles && tables) return r.bad("sonars", "give either sonar_angles_deg or [[" + r.field("sonars") + "]], not both");
  if (tables && (table.contains("sonar_half_angle_deg") || table.contains("sonar_min_range_m") ||
                 table.contains("sonar_max_range_m")))
    return r.bad("sonars", "the shared sonar_* cone keys apply only with sonar_angles_deg; set them in each [[" +
                               r.field("sonars") + "]]");
  if (angles) {
    const toml::array* a = angles->as_array();
    if (!a) return r.bad("sonar_angles_deg", "expected an array of numbers, got " + type_name(*angles));
    d.sonars.clear();
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& n = (*a)[i];
      if (!n.is_number())
        return r.bad("sonar_angles_deg[" + std::to_string(i) + "]", "expected a number, got " + type_name(n));
      SonarSpec s = shared;
      s.angle_deg = n.value<double>().value_or(0.0);
      d.sonars.push_back(s);
    }
  } else if (tables) {
    const toml::array* a = tables->as_array();
    if (!a || !a->is_array_of_tables()) return r.bad("sonars", "expected [[" + r.field("sonars") + "]] tables");
    d.sonars.clear();
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (t == nullptr) return r.bad("sonars", "expected [[" + r.field("sonars") + "]] tables");
      Reader s(*t, source, r.field("sonars") + "[" + std::to_string(i) + "]");
      SonarSpec spec;
      if (!t->contains("angle_deg")) return s.bad("angle_deg", "missing (required)");
      OBMS_TRY(s.number("angle_deg", spec.angle_deg));
      OBMS_TRY(s.number("half_angle_deg", spec.half_angle_deg));
      OBMS_TRY(s.number("min_range_m", spec.min_range_m));
      OBMS_TRY(s.number("max_range_m", spec.max_range_m));
      OBMS_TRY(s.no_unknown_keys());
      d.sonars.push_back(spec);
    }
  } else {
    for (auto& s : d.sonars) {
      const double angle = s.angle_deg;
      s = shared;
      s.angle_deg = angle;
    }
  }

  if (const toml::node* extra = r.find("extra_sensors")) {
    const toml::array* a = extra->as_array();
    if (!a || !a->is_array_of_tables())
      return r.bad("extra_sensors", "expected [[" + r.field("extra_sensors") + "]] tables");
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::table* t = (*a)[i].as_table();
      if (t == nullptr) return r.bad("extra_sensors", "expected [[" + r.field("extra_sensors") + "]] tables");
      Reader s(*t, source, r.field("extra_sensors") + "[" + std::to_string(i) + "]");
      ExtraSensorSpec e;
      OBMS_TRY(s.string("name", e.name));
      OBMS_TRY(s.string("unit", e.unit));
      if (e.name.empty()) return s.bad("name", "missing (required)");
      OBMS_TRY(s.no_unknown_keys());
      d.extra_sensors.push_back(e);
    }
    if (d.extra_sensors.size() > kMaxExtraSensors)
      return r.bad("extra_sensors", "at most " + std::to_string(kMaxExtraSensors) + " sensors");
  }
  OBMS_TRY(r.no_unknown_keys());
  if (auto v = sim::validate(to_body_spec(d), sim::SimOptions{}); !v) return checked(v.error(), source, prefix, "sim");
  return d;
}

common::Result<SimSettings> parse_sim(const toml::table& table, std::string_view source,
                                      const RobotDescription& description, std::string_view prefix) {
  SimSettings out;
  sim::SimOptions& o = out.options;
  Reader r(table, source, std::string(prefix));
  OBMS_TRY(r.string("world", out.world_file));
  OBMS_TRY(r.integer("seed", out.seed, 0, std::numeric_limits<std::int64_t>::max()));
  OBMS_TRY(r.integer("start", out.start, 0, 1000000));
  OBMS_TRY(r.number("physics_rate_hz", o.physics_rate_hz));
  OBMS_TRY(r.number("noise_scale", o.noise_scale));
  OBMS_TRY(r.number("body_inertia_kg_m2", o.body_inertia_kg_m2));
  OBMS_TRY(r.number("rolling_resistance", o.rolling_resistance));
  OBMS_TRY(r.number("caster_offset_m", o.caster_offset_m));
  OBMS_TRY(r.number("caster_trail_m", o.caster_trail_m));
  OBMS_TRY(r.number("scm_sample_period_s", o.scm_sample_period_s));
  OBMS_TRY(r.integer("bumper_count", o.bumper_count, 1, 8));
  OBMS_TRY(r.number("contact_margin_m", o.contact_margin_m));

  const auto section = [&](const char* key, auto&& read) -> common::Result<void> {
    const toml::node* n = r.find(key);
    if (!n) return {};
    const toml::table* t = n->as_table();
    if (!t) return r.bad(key, "expected a table, got " + type_name(*n));
    Reader s(*t, source, r.field(key));
    if (auto e = read(s); !e) return e;
    return s.no_unknown_keys();
  };
  OBMS_TRY(section("motor", [&](Reader& s) -> common::Result<void> {
    OBMS_TRY_IN(s.number("stall_torque_nm", o.motor.stall_torque_nm));
    OBMS_TRY_IN(s.number("no_load_speed_rad_s", o.motor.no_load_speed_rad_s));
    OBMS_TRY_IN(s.number("max_torque_nm", o.motor.max_torque_nm));
    OBMS_TRY_IN(s.number("rotor_inertia_kg_m2", o.motor.rotor_inertia_kg_m2));
    return {};
  }));
  OBMS_TRY(section("pid", [&](Reader& s) -> common::Result<void> {
    OBMS_TRY_IN(s.number("rate_hz", o.pid.rate_hz));
    OBMS_TRY_IN(s.number("kp", o.pid.kp));
    OBMS_TRY_IN(s.number("ki", o.pid.ki));
    OBMS_TRY_IN(s.number("kd", o.pid.kd));
    OBMS_TRY_IN(s.number("speed_window_s", o.pid.speed_window_s));
    return {};
  }));
  OBMS_TRY(section("noise", [&](Reader& s) -> common::Result<void> {
    OBMS_TRY_IN(s.number("sonar_sigma_m", o.noise.sonar_sigma_m));
    OBMS_TRY_IN(s.number("sonar_sigma_fraction", o.noise.sonar_sigma_fraction));
    OBMS_TRY_IN(s.number("sonar_dropout_probability", o.noise.sonar_dropout_probability));
    OBMS_TRY_IN(s.number("compass_sigma_deg", o.noise.compass_sigma_deg));
    OBMS_TRY_IN(s.number("caster_sigma_deg", o.noise.caster_sigma_deg));
    return {};
  }));
  OBMS_TRY(r.no_unknown_keys());
  if (auto v = sim::validate(to_body_spec(description), o); !v) return checked(v.error(), source, "robot", prefix);
  return out;
}

}  // namespace hal::config
