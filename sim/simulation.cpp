#include "sim/simulation.hpp"

#include <algorithm>
#include <limits>
#include <cmath>
#include <sstream>
#include <string>

#include "common/diff_drive.hpp"

namespace sim {

namespace {

constexpr double kGravity_m_s2 = 9.81;
// Rolling resistance is Coulomb-like; tanh over this speed [rad/s] smooths
// the sign change so a robot at rest stays at rest without chatter.
constexpr double kFrictionSmoothing_rad_s = 0.05;
// [m/s] in air at about 20 C: converts the ping interval into the distance
// a neighbour's echo has already travelled (cross-talk).
constexpr double kSpeedOfSound_m_s = 343.0;
// [m] two wall ends closer than this are one vertex (a corner).
constexpr double kVertexTolerance_m = 1e-6;

std::string value_text(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

common::Error bad(const std::string& field, const std::string& what) {
  return common::fail("bad_sim_options", field + ": " + what);
}

// Finite and > 0.
bool positive(double v) { return std::isfinite(v) && v > 0.0; }
// Finite and >= 0.
bool non_negative(double v) { return std::isfinite(v) && v >= 0.0; }

}  // namespace

common::Result<void> validate(const BodySpec& b, const SimOptions& o) {
  const auto need_pos = [](const char* f, double v) -> common::Result<void> {
    if (!positive(v)) return bad(f, "must be a finite number > 0, got " + value_text(v));
    return {};
  };
  const auto need_nonneg = [](const char* f, double v) -> common::Result<void> {
    if (!non_negative(v)) return bad(f, "must be a finite number >= 0, got " + value_text(v));
    return {};
  };
  common::Result<void> r;
#define OBMS_CHECK(expr) \
  if (r = (expr); !r) return r
  OBMS_CHECK(need_pos("robot.mass_kg", b.mass_kg));
  OBMS_CHECK(need_pos("robot.body_radius_m", b.body_radius_m));
  OBMS_CHECK(need_pos("robot.wheel_radius_m", b.wheel_radius_m));
  OBMS_CHECK(need_pos("robot.wheel_base_m", b.wheel_base_m));
  if (b.wheel_base_m > 2.0 * b.body_radius_m)
    return bad("robot.wheel_base_m", "wheels must fit inside the body: " + value_text(b.wheel_base_m) + " > 2 * body_radius_m");
  OBMS_CHECK(need_pos("robot.max_wheel_speed_rad_s", b.max_wheel_speed_rad_s));
  if (b.encoder_ticks_per_rev == 0) return bad("robot.encoder_ticks_per_rev", "must be >= 1");
  OBMS_CHECK(need_pos("robot.sonar_ping_interval_s", b.sonar_ping_interval_s));
  if (b.sonars.size() > kMaxSonars)
    return bad("robot.sonars", "at most " + std::to_string(kMaxSonars) + " sonars, got " + std::to_string(b.sonars.size()));
  for (std::size_t i = 0; i < b.sonars.size(); ++i) {
    const SonarSpec& s = b.sonars[i];
    const std::string f = "robot.sonars[" + std::to_string(i) + "]";
    if (!std::isfinite(s.angle_deg)) return bad(f + ".angle_deg", "must be finite");
    if (!(std::isfinite(s.half_angle_deg) && s.half_angle_deg > 0.0 && s.half_angle_deg < 90.0))
      return bad(f + ".half_angle_deg", "must be in (0, 90), got " + value_text(s.half_angle_deg));
    if (!non_negative(s.min_range_m)) return bad(f + ".min_range_m", "must be >= 0, got " + value_text(s.min_range_m));
    if (!(std::isfinite(s.max_range_m) && s.max_range_m > s.min_range_m))
      return bad(f + ".max_range_m", "must be > min_range_m (" + value_text(s.min_range_m) + "), got " + value_text(s.max_range_m));
  }

  OBMS_CHECK(need_pos("sim.physics_rate_hz", o.physics_rate_hz));
  if (o.physics_rate_hz > 1e6) return bad("sim.physics_rate_hz", "must be <= 1e6, got " + value_text(o.physics_rate_hz));
  OBMS_CHECK(need_pos("sim.pid.rate_hz", o.pid.rate_hz));
  {
    const double ratio = o.physics_rate_hz / o.pid.rate_hz;
    if (ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6)
      return bad("sim.pid.rate_hz", "physics_rate_hz (" + value_text(o.physics_rate_hz) + ") must be a whole multiple of it, got " +
                                        value_text(o.pid.rate_hz));
  }
  OBMS_CHECK(need_nonneg("sim.pid.kp", o.pid.kp));
  OBMS_CHECK(need_nonneg("sim.pid.ki", o.pid.ki));
  OBMS_CHECK(need_nonneg("sim.pid.kd", o.pid.kd));
  OBMS_CHECK(need_pos("sim.pid.speed_window_s", o.pid.speed_window_s));
  if (o.pid.speed_window_s * o.pid.rate_hz < 1.0 - 1e-9 || o.pid.speed_window_s > 1.0)
    return bad("sim.pid.speed_window_s", "must be between one PID period and 1 s, got " + value_text(o.pid.speed_window_s));
  if (b.sonar_ping_interval_s * o.physics_rate_hz < 1.0 - 1e-9)
    return bad("robot.sonar_ping_interval_s", "must be at least one physics substep (" + value_text(1.0 / o.physics_rate_hz) +
                                                  " s), got " + value_text(b.sonar_ping_interval_s));
  OBMS_CHECK(need_pos("sim.motor.stall_torque_nm", o.motor.stall_torque_nm));
  OBMS_CHECK(need_pos("sim.motor.no_load_speed_rad_s", o.motor.no_load_speed_rad_s));
  OBMS_CHECK(need_pos("sim.motor.max_torque_nm", o.motor.max_torque_nm));
  OBMS_CHECK(need_nonneg("sim.motor.rotor_inertia_kg_m2", o.motor.rotor_inertia_kg_m2));
  OBMS_CHECK(need_nonneg("sim.noise.sonar_sigma_m", o.noise.sonar_sigma_m));
  OBMS_CHECK(need_nonneg("sim.noise.sonar_sigma_fraction", o.noise.sonar_sigma_fraction));
  OBMS_CHECK(need_nonneg("sim.noise.sonar_dropout_probability", o.noise.sonar_dropout_probability));
  if (o.noise.sonar_dropout_probability > 1.0)
    return bad("sim.noise.sonar_dropout_probability", "must be <= 1, got " + value_text(o.noise.sonar_dropout_probability));
  OBMS_CHECK(need_nonneg("sim.noise.compass_sigma_deg", o.noise.compass_sigma_deg));
  OBMS_CHECK(need_nonneg("sim.noise.caster_sigma_deg", o.noise.caster_sigma_deg));
  OBMS_CHECK(need_nonneg("sim.noise_scale", o.noise_scale));
  // Within +-20 %: beyond that it is another robot, not a calibration error
  // (and a radius of 0 would stop the physics).
  for (const auto& [name, value] : {std::pair{"sim.wheel_error.left_radius_fraction", o.wheel_error.left_radius_fraction},
                                    std::pair{"sim.wheel_error.right_radius_fraction", o.wheel_error.right_radius_fraction},
                                    std::pair{"sim.wheel_error.base_fraction", o.wheel_error.base_fraction}}) {
    if (!std::isfinite(value) || std::abs(value) > 0.2) return bad(name, "must be within -0.2 .. 0.2, got " + value_text(value));
  }
  if (b.wheel_base_m * (1.0 + o.wheel_error.base_fraction) > 2.0 * b.body_radius_m)
    return bad("sim.wheel_error.base_fraction", "the true wheel base must fit inside the body");
  for (std::size_t i = 0; i < b.sonars.size(); ++i) {
    const double c = b.sonars[i].critical_angle_deg;
    if (!(std::isfinite(c) && c >= 0.0 && c < 90.0))
      return bad("robot.sonars[" + std::to_string(i) + "].critical_angle_deg", "must be in [0, 90) (0 = the model's default), got " + value_text(c));
  }
  if (!(std::isfinite(o.echo.critical_angle_deg) && o.echo.critical_angle_deg > 0.0 && o.echo.critical_angle_deg < 90.0))
    return bad("sim.echo.critical_angle_deg", "must be in (0, 90), got " + value_text(o.echo.critical_angle_deg));
  if (o.battery.enabled) {
    if (o.battery.cells_in_series < 1 || o.battery.cells_in_series > 16)
      return bad("sim.battery.cells_in_series", "must be 1..16, got " + std::to_string(o.battery.cells_in_series));
    OBMS_CHECK(need_pos("sim.battery.capacity_ah", o.battery.capacity_ah));
    if (!(o.battery.initial_charge_fraction >= 0.0 && o.battery.initial_charge_fraction <= 1.0))
      return bad("sim.battery.initial_charge_fraction", "must be in [0, 1], got " + value_text(o.battery.initial_charge_fraction));
    OBMS_CHECK(need_nonneg("sim.battery.internal_resistance_ohm", o.battery.internal_resistance_ohm));
    OBMS_CHECK(need_nonneg("sim.battery.base_load_w", o.battery.base_load_w));
    if (!(o.battery.drive_efficiency > 0.0 && o.battery.drive_efficiency <= 1.0))
      return bad("sim.battery.drive_efficiency", "must be in (0, 1], got " + value_text(o.battery.drive_efficiency));
    OBMS_CHECK(need_nonneg("sim.battery.copper_loss_w_per_nm2", o.battery.copper_loss_w_per_nm2));
    OBMS_CHECK(need_nonneg("sim.battery.heat_capacity_j_per_k", o.battery.heat_capacity_j_per_k));
    OBMS_CHECK(need_nonneg("sim.battery.cooling_w_per_k", o.battery.cooling_w_per_k));
  }
  OBMS_CHECK(need_nonneg("sim.echo.edge_range_m", o.echo.edge_range_m));
  if (!(o.echo.crosstalk_probability >= 0.0 && o.echo.crosstalk_probability <= 1.0))
    return bad("sim.echo.crosstalk_probability", "must be in [0, 1], got " + value_text(o.echo.crosstalk_probability));
  if (!(o.traction.friction_coefficient >= 0.0 && o.traction.friction_coefficient <= 2.0))
    return bad("sim.traction.friction_coefficient", "must be in [0, 2] (0 = no traction limit), got " + value_text(o.traction.friction_coefficient));
  if (!(o.traction.drive_load_fraction > 0.0 && o.traction.drive_load_fraction <= 1.0))
    return bad("sim.traction.drive_load_fraction", "must be in (0, 1], got " + value_text(o.traction.drive_load_fraction));
  // A slipping wheel turns by its own inertia: without one it would spin up instantly.
  if (o.traction.friction_coefficient > 0.0 && !(o.motor.rotor_inertia_kg_m2 > 0.0))
    return bad("sim.motor.rotor_inertia_kg_m2", "must be > 0 with a traction limit (sim.traction.friction_coefficient)");
  OBMS_CHECK(need_pos("sim.body_inertia_kg_m2", o.body_inertia_kg_m2));
  OBMS_CHECK(need_nonneg("sim.rolling_resistance", o.rolling_resistance));
  OBMS_CHECK(need_nonneg("sim.caster_offset_m", o.caster_offset_m));
  OBMS_CHECK(need_pos("sim.caster_trail_m", o.caster_trail_m));
  OBMS_CHECK(need_pos("sim.scm_sample_period_s", o.scm_sample_period_s));
  if (o.scm_sample_period_s * o.physics_rate_hz < 1.0 - 1e-9)
    return bad("sim.scm_sample_period_s", "must be at least one physics substep, got " + value_text(o.scm_sample_period_s));
  if (o.bumper_count < 1 || o.bumper_count > 8)
    return bad("sim.bumper_count", "must be 1..8, got " + std::to_string(o.bumper_count));
  OBMS_CHECK(need_nonneg("sim.contact_margin_m", o.contact_margin_m));
  if (o.contact_margin_m >= b.body_radius_m) return bad("sim.contact_margin_m", "must be < body_radius_m");
#undef OBMS_CHECK
  return {};
}

double exact_sonar_range(const World& world, const Pose& pose, double body_radius_m, const SonarSpec& spec) noexcept {
  const double axis = pose.heading_rad + deg_to_rad(spec.angle_deg);
  const Vec2 centre{pose.x_m, pose.y_m};
  const Cone cone = Cone::make(centre + body_radius_m * unit(axis), axis, deg_to_rad(spec.half_angle_deg));
  double d = kNoHit;
  for (const auto& w : world.walls) d = std::min(d, cone_distance(cone, w));
  for (const auto& c : world.circles) d = std::min(d, cone_distance(cone, c));
  if (d > spec.max_range_m) return spec.max_range_m;
  if (d < spec.min_range_m) return spec.min_range_m;
  return d;
}

void make_realistic(SimOptions& options) noexcept {
  options.echo.enabled = true;
  options.echo.crosstalk_probability = kRealisticCrosstalkProbability;
  if (options.traction.friction_coefficient == 0.0) options.traction.friction_coefficient = kRealisticFrictionCoefficient;
}

namespace {

// True when nothing blocks the straight path of length d from p along the
// unit vector u: sound reaches a reflector only in line of sight.
bool clear_path(const World& world, Vec2 p, Vec2 u, double d) noexcept {
  const double limit = d - 1e-6;
  for (const auto& s : world.walls)
    if (ray_distance(p, u, s) < limit) return false;
  for (const auto& c : world.circles)
    if (ray_distance(p, u, c) < limit) return false;
  return true;
}

// What a wall end at v (the wall's other end a) is for a listener at p: a
// concave corner (a retro-reflector), an edge (diffracts), or nothing (the
// wall continues straight on through another wall).
enum class Vertex { edge, corner, straight };

Vertex classify(const World& world, std::size_t wall, Vec2 v, Vec2 a, Vec2 p) noexcept {
  Vertex kind = Vertex::edge;
  for (std::size_t j = 0; j < world.walls.size(); ++j) {
    if (j == wall) continue;
    const Segment& s = world.walls[j];
    Vec2 b;
    if (norm(s.a - v) < kVertexTolerance_m) b = s.b;
    else if (norm(s.b - v) < kVertexTolerance_m) b = s.a;
    else continue;
    const Vec2 va = a - v;
    const Vec2 vb = b - v;
    const Vec2 vp = p - v;
    const double turn = cross(va, vb);
    if (std::abs(turn) <= 1e-12 * norm(va) * norm(vb)) {
      if (dot(va, vb) < 0.0 && kind == Vertex::edge) kind = Vertex::straight;
      continue;
    }
    // p inside the wedge a-v-b (less than 180 deg): it looks into the corner.
    const bool inside = turn > 0.0 ? (cross(va, vp) > 0.0 && cross(vp, vb) > 0.0)
                                   : (cross(va, vp) < 0.0 && cross(vp, vb) < 0.0);
    if (inside) return Vertex::corner;
  }
  return kind;
}

}  // namespace

double echo_sonar_range(const World& world, const Pose& pose, double body_radius_m, const SonarSpec& spec,
                        const EchoOptions& echo) noexcept {
  const double axis_rad = pose.heading_rad + deg_to_rad(spec.angle_deg);
  const Vec2 centre{pose.x_m, pose.y_m};
  const Cone cone = Cone::make(centre + body_radius_m * unit(axis_rad), axis_rad, deg_to_rad(spec.half_angle_deg));
  const double critical_deg = spec.critical_angle_deg > 0.0 ? spec.critical_angle_deg : echo.critical_angle_deg;
  const double cos_critical = std::cos(deg_to_rad(critical_deg));
  const Vec2 p = cone.apex;
  double d = kNoHit;
  // Flat walls reflect like mirrors: the only sound that comes back left
  // along the normal from the sensor to the wall's line, so the wall
  // echoes when that normal meets the wall itself and lies within the
  // critical angle of the beam's axis; the reading is its length.
  for (const auto& s : world.walls) {
    const Vec2 ab = s.b - s.a;
    const double t = dot(p - s.a, ab) / dot(ab, ab);
    if (t <= 0.0 || t >= 1.0) continue;  // the normal misses the wall: only its ends can echo (below)
    const Vec2 foot = s.a + t * ab;
    const double dist = norm(foot - p);
    if (dist <= 0.0) return spec.min_range_m;
    const Vec2 u = (1.0 / dist) * (foot - p);
    if (dot(u, cone.axis) < cos_critical || dist >= d) continue;
    if (clear_path(world, p, u, dist)) d = dist;
  }
  // A cylinder always has a normal towards the sensor, through its centre.
  for (const auto& c : world.circles) {
    const Vec2 w = c.centre - p;
    const double dc = norm(w);
    if (dc <= c.radius_m) return spec.min_range_m;
    const Vec2 u = (1.0 / dc) * w;
    const double dist = dc - c.radius_m;
    if (dot(u, cone.axis) < cos_critical || dist >= d) continue;
    if (clear_path(world, p, u, dist)) d = dist;
  }
  // Wall ends in the cone: a concave corner sends the sound back whatever
  // the angle (two mirrors at a right angle retro-reflect); a free end or a
  // convex corner scatters a weak echo heard only within edge_range_m.
  for (std::size_t i = 0; i < world.walls.size(); ++i) {
    const Segment& s = world.walls[i];
    for (const auto& [v, a] : {std::pair{s.a, s.b}, std::pair{s.b, s.a}}) {
      if (!in_cone(cone, v)) continue;
      const double dist = norm(v - p);
      if (dist >= d) continue;
      const Vertex kind = classify(world, i, v, a, p);
      if (kind == Vertex::straight || (kind == Vertex::edge && dist > echo.edge_range_m)) continue;
      if (dist <= 0.0) return spec.min_range_m;
      if (clear_path(world, p, (1.0 / dist) * (v - p), dist)) d = dist;
    }
  }
  if (d > spec.max_range_m) return spec.max_range_m;
  if (d < spec.min_range_m) return spec.min_range_m;
  return d;
}

std::uint8_t bumper_bits(const World& world, const Pose& pose, double radius_m, double margin_m,
                         std::uint8_t count) noexcept {
  if (count == 0) return 0;
  const Vec2 centre{pose.x_m, pose.y_m};
  const double reach = radius_m + margin_m;
  const double segment_rad = 2.0 * kPi / count;
  std::uint8_t bits = 0;
  const auto press = [&](Vec2 contact) {
    const Vec2 d = contact - centre;
    // Bearing of the contact point relative to the heading in [0, 2pi),
    // shifted by half a segment so segment 0 is centred straight ahead.
    double bearing = std::atan2(d.y, d.x) - pose.heading_rad + segment_rad / 2.0;
    bearing = std::fmod(bearing, 2.0 * kPi);
    if (bearing < 0.0) bearing += 2.0 * kPi;
    auto i = static_cast<unsigned>(bearing / segment_rad);
    if (i >= count) i = count - 1u;
    bits = static_cast<std::uint8_t>(bits | (1u << i));
  };
  for (const auto& w : world.walls) {
    const Vec2 q = closest_point(centre, w);
    if (norm(q - centre) <= reach) press(q);
  }
  for (const auto& c : world.circles) {
    if (norm(c.centre - centre) <= reach + c.radius_m) press(c.centre);
  }
  return bits;
}

common::Result<Simulation> Simulation::create(World world, BodySpec body, SimOptions options, std::uint64_t seed) {
  if (auto r = validate(body, options); !r) return std::move(r).error();
  if ((world.friction_coefficient > 0.0 || !world.floors.empty()) && !(options.motor.rotor_inertia_kg_m2 > 0.0))
    return bad("sim.motor.rotor_inertia_kg_m2", "must be > 0 in world '" + world.name + "', which limits traction (friction, floors)");
  Simulation s(std::move(world), std::move(body), options, seed);
  if (auto r = s.place(s.world_.starts.front()); !r) return std::move(r).error();
  return s;
}

Simulation::Simulation(World world, BodySpec body, SimOptions options, std::uint64_t seed)
    : world_(std::move(world)), body_(std::move(body)), options_(options), rng_(seed), battery_(options.battery) {
  dt_s_ = 1.0 / options_.physics_rate_hz;
  substep_ = common::from_seconds(dt_s_);
  // Timing is kept in whole substeps so it never drifts.
  dt_s_ = common::to_seconds(substep_);
  pid_every_ = static_cast<std::uint64_t>(std::llround(options_.physics_rate_hz / options_.pid.rate_hz));
  ping_every_ = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(body_.sonar_ping_interval_s / dt_s_)));
  scm_every_ = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(options_.scm_sample_period_s / dt_s_)));
  const auto window = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(options_.pid.speed_window_s * options_.pid.rate_hz)));
  tick_history_.assign(window + 1, std::array<std::int64_t, 2>{});
  sensors_.sonar_count = body_.sonars.size();
  options_.noise_scale = std::max(0.0, options_.noise_scale);
  traction_limited_ = options_.traction.friction_coefficient > 0.0 || world_.friction_coefficient > 0.0 || !world_.floors.empty();
  sensors_.battery_present = options_.battery.enabled;
  sensors_.battery = battery_.reading();
}

void Simulation::set_battery_charge(double fraction) noexcept {
  battery_.set_charge_fraction(fraction);
  battery_.step(0.0, 0.0);
  sensors_.battery = battery_.reading();
}

common::Result<void> Simulation::place(const Pose& pose) {
  if (!std::isfinite(pose.x_m) || !std::isfinite(pose.y_m) || !std::isfinite(pose.heading_rad))
    return common::fail("bad_pose", "pose must be finite");
  const Vec2 c{pose.x_m, pose.y_m};
  if (world_.overlaps(c, body_.body_radius_m))
    return common::fail("collision", "a body of radius " + value_text(body_.body_radius_m) + " m at (" + value_text(pose.x_m) + ", " +
                                         value_text(pose.y_m) + ") overlaps an obstacle in world '" + world_.name + "'");
  pose_ = Pose{pose.x_m, pose.y_m, wrap_rad(pose.heading_rad)};
  v_m_s_ = 0.0;
  w_rad_s_ = 0.0;
  caster_rad_ = 0.0;
  setpoint_rad_s_ = {0.0, 0.0};
  duty_ = {0.0, 0.0};
  integral_ = {0.0, 0.0};
  prev_measured_ = {0.0, 0.0};
  history_pos_ = 0;
  history_filled_ = 0;
  estop_cause_ = EstopCause::none;
  sensors_.estop = false;
  sensors_.wheel_speed_rad_s = {0.0, 0.0};
  sensors_.motor_power = power_;
  wheel_rad_s_ = {0.0, 0.0};
  slipping_ = {false, false};
  last_pinged_ = kMaxSonars;
  for (std::size_t i = 0; i < body_.sonars.size(); ++i) fire_sonar(i);
  next_sonar_ = 0;
  sample_scm();
  update_bumpers();
  return {};
}

void Simulation::set_wheel_setpoints(double left_rad_s, double right_rad_s) noexcept {
  const double lim = body_.max_wheel_speed_rad_s;
  const auto clamp = [lim](double v) { return std::isfinite(v) ? std::clamp(v, -lim, lim) : 0.0; };
  setpoint_rad_s_ = {clamp(left_rad_s), clamp(right_rad_s)};
}

void Simulation::set_motor_power(bool on) noexcept {
  power_ = on;
  if (!on) setpoint_rad_s_ = {0.0, 0.0};
  sensors_.motor_power = power_ && !sensors_.estop;
}

void Simulation::emergency_stop() noexcept {
  if (!sensors_.estop) estop_cause_ = EstopCause::command;
  sensors_.estop = true;
  setpoint_rad_s_ = {0.0, 0.0};
  sensors_.motor_power = false;
}

void Simulation::reset_emergency_stop() noexcept {
  sensors_.estop = false;
  estop_cause_ = EstopCause::none;
  setpoint_rad_s_ = {0.0, 0.0};
  integral_ = {0.0, 0.0};
  sensors_.motor_power = power_;
}

void Simulation::set_noise_scale(double scale) noexcept {
  options_.noise_scale = std::isfinite(scale) ? std::max(0.0, scale) : 0.0;
}

void Simulation::reseed(std::uint64_t seed) noexcept {
  rng_.seed(seed);
  normal_.reset();
  uniform_.reset();
}

std::array<double, 2> Simulation::true_wheel_radius_m() const noexcept {
  return {body_.wheel_radius_m * (1.0 + options_.wheel_error.left_radius_fraction),
          body_.wheel_radius_m * (1.0 + options_.wheel_error.right_radius_fraction)};
}

double Simulation::true_wheel_base_m() const noexcept {
  return body_.wheel_base_m * (1.0 + options_.wheel_error.base_fraction);
}

std::array<double, 2> Simulation::true_wheel_speed_rad_s() const noexcept {
  // With a traction limit the wheels turn on their own and may slip.
  if (traction_limited_) return wheel_rad_s_;
  // Per wheel, with the true geometry: a wheel of another radius turns at
  // another rate for the same ground speed, which is what the encoders count.
  const auto r = true_wheel_radius_m();
  const double half_base = true_wheel_base_m() / 2.0;
  return {(v_m_s_ - w_rad_s_ * half_base) / r[0], (v_m_s_ + w_rad_s_ * half_base) / r[1]};
}

double Simulation::gaussian(double sigma) noexcept { return sigma * normal_(rng_); }

void Simulation::fire_sonar(std::size_t i) noexcept {
  const SonarSpec& spec = body_.sonars[i];
  const double scale = options_.noise_scale;
  const bool echo_model = options_.echo.enabled && scale > 0.0;
  const double exact = echo_model ? echo_sonar_range(world_, pose_, body_.body_radius_m, spec, options_.echo)
                                  : exact_sonar_range(world_, pose_, body_.body_radius_m, spec);
  // Always the same draws per ping (two, three with cross-talk on), so the
  // noise stream does not depend on the geometry.
  const double u = uniform_(rng_);
  const double n = normal_(rng_);
  const bool crosstalk_on = echo_model && options_.echo.crosstalk_probability > 0.0;
  const double crosstalk_u = crosstalk_on ? uniform_(rng_) : 1.0;
  double reading = exact;
  if (exact < spec.max_range_m) {
    if (u < options_.noise.sonar_dropout_probability * scale) {
      reading = spec.max_range_m;  // lost echo
    } else {
      const double sigma = scale * (options_.noise.sonar_sigma_m + options_.noise.sonar_sigma_fraction * exact);
      reading = std::clamp(exact + sigma * n, spec.min_range_m, spec.max_range_m);
    }
  }
  // Cross-talk: the sonar fired one interval earlier still has its echo on
  // the way; if this one hears it, the echo has already covered c x interval
  // of its path, so it reads that much short of the neighbour's distance.
  if (crosstalk_on && crosstalk_u < options_.echo.crosstalk_probability * scale && last_pinged_ != i &&
      last_pinged_ < kMaxSonars) {
    const double heard = last_echo_m_ - kSpeedOfSound_m_s * body_.sonar_ping_interval_s / 2.0;
    if (heard > spec.min_range_m && heard < reading) reading = heard;
  }
  last_pinged_ = i;
  last_echo_m_ = exact < spec.max_range_m ? exact : 0.0;  // 0: no echo to overhear
  sensors_.sonar_range_m[i] = reading;
  ++sensors_.sonar_pings[i];
}

void Simulation::sample_scm() noexcept {
  const double scale = options_.noise_scale;
  // Steel nearby bends the field: the world's magnetic zones add their
  // offset here (a property of the place, not noise: not scaled).
  const double disturbance = world_.magnetic_zones.empty() ? 0.0 : world_.magnetic_offset_deg({pose_.x_m, pose_.y_m});
  sensors_.compass_heading_deg =
      wrap_deg(rad_to_deg(pose_.heading_rad) + disturbance + gaussian(scale * options_.noise.compass_sigma_deg));
  sensors_.caster_angle_deg = wrap_deg(rad_to_deg(caster_rad_) + gaussian(scale * options_.noise.caster_sigma_deg));
}

void Simulation::update_bumpers() noexcept {
  sensors_.bumper_bits = bumper_bits(world_, pose_, body_.body_radius_m, options_.contact_margin_m, options_.bumper_count);
}

void Simulation::move_body(double dt) noexcept {
  const Vec2 p0{pose_.x_m, pose_.y_m};
  const double mid_heading = pose_.heading_rad + 0.5 * w_rad_s_ * dt;
  const Vec2 p1 = p0 + (v_m_s_ * dt) * unit(mid_heading);
  pose_.heading_rad = wrap_rad(pose_.heading_rad + w_rad_s_ * dt);
  if (v_m_s_ == 0.0) return;
  const double r = body_.body_radius_m;
  if (!world_.overlaps(p1, r)) {
    pose_.x_m = p1.x;
    pose_.y_m = p1.y;
    return;
  }
  // Blocked: move as far as the body goes without overlapping (bisection on
  // the step; p0 is free by invariant), then the wheels stall against the
  // obstacle and the bumper trips the sensor board's emergency stop.
  double lo = 0.0;
  double hi = 1.0;
  for (int k = 0; k < 30; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (world_.overlaps(p0 + mid * (p1 - p0), r)) hi = mid; else lo = mid;
  }
  const Vec2 p = p0 + lo * (p1 - p0);
  pose_.x_m = p.x;
  pose_.y_m = p.y;
  v_m_s_ = 0.0;
  ++collisions_;
  if (!sensors_.estop) estop_cause_ = EstopCause::collision;
  sensors_.estop = true;
  sensors_.motor_power = false;
  setpoint_rad_s_ = {0.0, 0.0};
}

void Simulation::step() noexcept {
  const double dt = dt_s_;
  const auto r_w = true_wheel_radius_m();
  const double half_base = true_wheel_base_m() / 2.0;
  const bool driven = power_ && !sensors_.estop;

  // MCM: measure each wheel from its encoder over the window, run the PID.
  if (substep_count_ % pid_every_ == 0) {
    const double pid_dt = dt * static_cast<double>(pid_every_);
    tick_history_[history_pos_] = sensors_.encoder_ticks;
    const std::size_t n = tick_history_.size();
    if (history_filled_ < n) ++history_filled_;
    const std::size_t span = history_filled_ - 1;  // PID periods covered
    const std::size_t oldest = (history_pos_ + n - span) % n;
    history_pos_ = (history_pos_ + 1) % n;
    const double rad_per_tick = 2.0 * kPi / body_.encoder_ticks_per_rev;
    for (std::size_t i = 0; i < 2; ++i) {
      double measured = 0.0;
      if (span > 0) {
        const auto dticks = sensors_.encoder_ticks[i] - tick_history_[oldest][i];
        measured = static_cast<double>(dticks) * rad_per_tick / (pid_dt * static_cast<double>(span));
      }
      sensors_.wheel_speed_rad_s[i] = measured;
      if (driven) {
        const double e = setpoint_rad_s_[i] - measured;
        const double d = -options_.pid.kd * (measured - prev_measured_[i]) / pid_dt;
        const double p = options_.pid.kp * e;
        const double integral_before = integral_[i];
        integral_[i] += e * pid_dt;
        double u = p + options_.pid.ki * integral_[i] + d;
        // Anti-windup: do not integrate further into saturation.
        if ((u > 1.0 && e > 0.0) || (u < -1.0 && e < 0.0)) {
          integral_[i] = integral_before;
          u = p + options_.pid.ki * integral_[i] + d;
        }
        duty_[i] = std::clamp(u, -1.0, 1.0);
      } else {
        duty_[i] = 0.0;
        integral_[i] = 0.0;
      }
      prev_measured_[i] = measured;
    }
  }
  if (!driven) duty_ = {0.0, 0.0};

  if (traction_limited_) {
    step_with_traction(r_w, half_base, dt);
  } else {
  // Motors and body: wheels roll without slipping, so the two wheel speeds
  // are the body's forward speed and turn rate in other coordinates.
  const auto wheel = true_wheel_speed_rad_s();
  const MotorOptions& m = options_.motor;
  std::array<double, 2> force_n{};
  double rotor_mass_kg = 0.0;  // the rotors' inertia as mass at the contact points
  for (std::size_t i = 0; i < 2; ++i) {
    const double rr_torque = options_.rolling_resistance * body_.mass_kg * kGravity_m_s2 / 2.0 * r_w[i];
    const double motor = std::clamp(m.stall_torque_nm * (duty_[i] - wheel[i] / m.no_load_speed_rad_s), -m.max_torque_nm,
                                    m.max_torque_nm);
    const double friction = rr_torque * std::tanh(wheel[i] / kFrictionSmoothing_rad_s);
    motor_torque_nm_[i] = motor;
    force_n[i] = (motor - friction) / r_w[i];
    rotor_mass_kg += m.rotor_inertia_kg_m2 / (r_w[i] * r_w[i]);
  }
  const double mass_eff = body_.mass_kg + rotor_mass_kg;
  const double inertia_eff = options_.body_inertia_kg_m2 + rotor_mass_kg * half_base * half_base;
  v_m_s_ += (force_n[kLeft] + force_n[kRight]) / mass_eff * dt;
  w_rad_s_ += (force_n[kRight] - force_n[kLeft]) * half_base / inertia_eff * dt;

  move_body(dt);
  }

  // Encoders count the wheels' actual rotation.
  const auto turned = true_wheel_speed_rad_s();
  for (std::size_t i = 0; i < 2; ++i) {
    wheel_angle_rad_[i] += turned[i] * dt;
    sensors_.encoder_ticks[i] =
        static_cast<std::int64_t>(std::floor(wheel_angle_rad_[i] / (2.0 * kPi) * body_.encoder_ticks_per_rev));
  }

  // Caster: its wheel cannot slip sideways, which turns it towards the
  // direction its pivot (caster_offset_m behind the axle) moves in:
  //   dphi/dt = (-v sin(phi) - w d cos(phi)) / trail - w.
  {
    const double d = options_.caster_offset_m;
    const double trail = options_.caster_trail_m;
    const double rate = (-v_m_s_ * std::sin(caster_rad_) - w_rad_s_ * d * std::cos(caster_rad_)) / trail - w_rad_s_;
    caster_rad_ = wrap_rad(caster_rad_ + rate * dt);
  }

  // The pack: the base load, plus the motors while they are driven (a
  // braking winding is shorted by the driver and takes nothing).
  if (options_.battery.enabled) {
    double load_w = options_.battery.base_load_w;
    if (driven) {
      const auto shaft = true_wheel_speed_rad_s();
      for (std::size_t i = 0; i < 2; ++i) load_w += motor_power_w(options_.battery, motor_torque_nm_[i], shaft[i]);
    }
    battery_.step(dt, load_w);
    sensors_.battery = battery_.reading();
  }

  update_bumpers();
  time_ += substep_;
  ++substep_count_;
  if (substep_count_ % scm_every_ == 0) sample_scm();
  if (substep_count_ % ping_every_ == 0 && !body_.sonars.empty()) {
    fire_sonar(next_sonar_);
    next_sonar_ = (next_sonar_ + 1) % body_.sonars.size();
  }
}

void Simulation::step_with_traction(const std::array<double, 2>& r_w, double half_base, double dt) noexcept {
  // Each wheel turns by its own inertia J: J dw_i/dt = T_i - r_i F_i, where
  // F_i is the floor's push on the body at the wheel. A gripping wheel's F
  // is whatever keeps its rim moving with the floor (two linear equations
  // with the body's M dv/dt = F_L + F_R, I dw/dt = (F_R - F_L) h); when that
  // exceeds friction x load the wheel slips and F is the sliding friction,
  // against the slip, until the slip reverses and it grips again.
  const MotorOptions& m = options_.motor;
  const double J = m.rotor_inertia_kg_m2;
  const double M = body_.mass_kg;
  const double I = options_.body_inertia_kg_m2;
  const double h = half_base;
  const double load_n = options_.traction.drive_load_fraction * M * kGravity_m_s2 / 2.0;
  const Vec2 centre{pose_.x_m, pose_.y_m};
  const Vec2 left_dir = unit(pose_.heading_rad + kPi / 2.0);
  const std::array<Vec2, 2> contact{centre + h * left_dir, centre - h * left_dir};
  std::array<double, 2> limit{};
  for (std::size_t i = 0; i < 2; ++i) {
    const double mu = world_.friction_at(contact[i], options_.traction.friction_coefficient);
    limit[i] = mu > 0.0 ? mu * load_n : std::numeric_limits<double>::infinity();
  }
  std::array<double, 2> torque{};
  for (std::size_t i = 0; i < 2; ++i) {
    const double rr_torque = options_.rolling_resistance * M * kGravity_m_s2 / 2.0 * r_w[i];
    const double motor = std::clamp(m.stall_torque_nm * (duty_[i] - wheel_rad_s_[i] / m.no_load_speed_rad_s),
                                    -m.max_torque_nm, m.max_torque_nm);
    motor_torque_nm_[i] = motor;
    torque[i] = motor - rr_torque * std::tanh(wheel_rad_s_[i] / kFrictionSmoothing_rad_s);
  }
  const std::array<double, 2> ground{v_m_s_ - w_rad_s_ * h, v_m_s_ + w_rad_s_ * h};  // rim speed the floor asks for
  const double k1 = 1.0 / M + h * h / I;
  const double k2 = 1.0 / M - h * h / I;
  std::array<double, 2> a{r_w[0] * r_w[0] / J, r_w[1] * r_w[1] / J};
  std::array<double, 2> rhs{r_w[0] * torque[0] / J, r_w[1] * torque[1] / J};
  std::array<double, 2> force{};
  std::array<double, 2> slip_sign{};
  for (std::size_t i = 0; i < 2; ++i) {
    const double s = r_w[i] * wheel_rad_s_[i] - ground[i];
    slip_sign[i] = s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
  }
  // At most three rounds: each can only move a wheel from gripping to slipping.
  for (int round = 0; round < 3; ++round) {
    for (std::size_t i = 0; i < 2; ++i)
      if (slipping_[i]) force[i] = limit[i] * slip_sign[i];
    if (!slipping_[0] && !slipping_[1]) {
      const double det = (a[0] + k1) * (a[1] + k1) - k2 * k2;
      force[0] = (rhs[0] * (a[1] + k1) - k2 * rhs[1]) / det;
      force[1] = ((a[0] + k1) * rhs[1] - k2 * rhs[0]) / det;
    } else {
      for (std::size_t i = 0; i < 2; ++i)
        if (!slipping_[i]) force[i] = (rhs[i] - k2 * force[1 - i]) / (a[i] + k1);
    }
    bool changed = false;
    for (std::size_t i = 0; i < 2; ++i) {
      if (!slipping_[i] && std::abs(force[i]) > limit[i]) {
        slipping_[i] = true;
        slip_sign[i] = force[i] > 0.0 ? 1.0 : -1.0;
        changed = true;
      }
    }
    if (!changed) break;
  }
  for (std::size_t i = 0; i < 2; ++i) wheel_rad_s_[i] += (torque[i] - r_w[i] * force[i]) / J * dt;
  v_m_s_ += (force[0] + force[1]) / M * dt;
  w_rad_s_ += (force[1] - force[0]) * h / I * dt;
  const auto collisions_before = collisions_;
  move_body(dt);
  const std::array<double, 2> after{v_m_s_ - w_rad_s_ * h, v_m_s_ + w_rad_s_ * h};
  bool slipped = false;
  for (std::size_t i = 0; i < 2; ++i) {
    // A gripping wheel's rim moves with the floor exactly (no drift of the
    // constraint); a slipping one grips again when its slip changes sign,
    // and so does a wheel whose body was stopped by an obstacle (as in the
    // no-slip model, the stall stops the wheels with the body).
    const double s = r_w[i] * wheel_rad_s_[i] - after[i];
    if (slipping_[i] && s * slip_sign[i] <= 0.0) slipping_[i] = false;
    if (collisions_ != collisions_before) slipping_[i] = false;
    if (!slipping_[i]) wheel_rad_s_[i] = after[i] / r_w[i];
    slipped = slipped || slipping_[i];
  }
  if (slipped) ++slip_substeps_;
}

void Simulation::advance_to(common::Duration t) noexcept {
  while (time_ + substep_ <= t) step();
}

}  // namespace sim
