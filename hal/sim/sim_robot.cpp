#include "hal/sim/sim_robot.hpp"

#include <cmath>
#include <limits>

namespace hal {

static_assert(sim::kMaxSonars == kMaxSonars, "sim and HAL sonar capacities must match");

sim::BodySpec to_body_spec(const RobotDescription& d) {
  sim::BodySpec b;
  b.mass_kg = d.mass_kg;
  b.body_radius_m = d.body_radius_m;
  b.wheel_radius_m = d.wheel_radius_m;
  b.wheel_base_m = d.wheel_base_m;
  b.max_wheel_speed_rad_s = d.max_wheel_speed_rad_s;
  b.encoder_ticks_per_rev = d.encoder_ticks_per_rev;
  b.sonar_ping_interval_s = d.sonar_ping_interval_s;
  b.sonars.clear();
  for (const auto& s : d.sonars) b.sonars.push_back({s.angle_deg, s.half_angle_deg, s.min_range_m, s.max_range_m});
  return b;
}

SimRobot::SimRobot(sim::World world, RobotDescription description, sim::SimOptions options, std::uint64_t seed,
                   std::size_t start)
    : world_(std::move(world)), description_(std::move(description)), options_(options), seed_(seed), start_(start) {}

common::Result<void> SimRobot::on_configure() {
  if (description_.extra_sensors.size() > kMaxExtraSensors)
    return common::fail("bad_robot", "robot.extra_sensors: at most " + std::to_string(kMaxExtraSensors) + " sensors");
  if (start_ >= world_.starts.size())
    return common::fail("bad_sim_options", "sim.start: world '" + world_.name + "' has " +
                                               std::to_string(world_.starts.size()) + " starts, index " +
                                               std::to_string(start_) + " does not exist");
  auto s = sim::Simulation::create(world_, to_body_spec(description_), options_, seed_);
  if (!s) return std::move(s).error();
  if (start_ != 0) {
    if (auto r = s->place(world_.starts[start_]); !r) return std::move(r).error();
  }
  sim_.emplace(std::move(s).value());
  return {};
}

common::Result<void> SimRobot::on_activate() {
  sim_->set_wheel_setpoints(0.0, 0.0);
  sim_->set_motor_power(true);
  return {};
}

common::Result<void> SimRobot::on_deactivate() {
  sim_->set_wheel_setpoints(0.0, 0.0);
  sim_->set_motor_power(false);
  return {};
}

Status SimRobot::read(common::Duration now, SensorFrame& out) noexcept {
  if (!sim_) return Status::error;
  sim_->advance_to(now);
  const sim::SensorState& s = sim_->sensors();
  out.t = now;
  out.sonar_count = s.sonar_count;
  out.sonar_range_m = s.sonar_range_m;
  out.compass_heading_deg = description_.has_compass ? s.compass_heading_deg : 0.0;
  out.caster_angle_deg = description_.has_caster_sensor ? s.caster_angle_deg : 0.0;
  out.encoder_ticks = s.encoder_ticks;
  out.wheel_speed_rad_s = s.wheel_speed_rad_s;
  out.bumper_bits = s.bumper_bits;
  out.estop = s.estop;
  out.health = BoardHealth{};
  out.extra_count = description_.extra_sensors.size();
  out.extra.fill(0.0);
  for (std::size_t i = 0; i < out.extra_count; ++i) out.extra[i] = std::numeric_limits<double>::quiet_NaN();
  const sim::Pose& p = sim_->pose();
  out.truth = Pose2D{p.x_m, p.y_m, p.heading_rad};
  out.battery.present = s.battery_present;
  if (s.battery_present) {
    out.battery.voltage_v = s.battery.voltage_v;
    out.battery.current_a = s.battery.current_a;
    out.battery.charge_fraction = s.battery.charge_fraction;
    out.battery.temperature_c = s.battery.temperature_c;
  }
  return Status::ok;
}

Status SimRobot::write(const WheelCommand& cmd) noexcept {
  if (!sim_ || state() != State::active) return Status::error;
  sim_->set_wheel_setpoints(cmd.left_rad_s, cmd.right_rad_s);
  return Status::ok;
}

Status SimRobot::emergency_stop() noexcept {
  if (!sim_) return Status::error;
  sim_->emergency_stop();
  return Status::ok;
}

Status SimRobot::reset_emergency_stop() noexcept {
  if (!sim_) return Status::error;
  sim_->reset_emergency_stop();
  return Status::ok;
}

common::Result<void> SimRobot::place(const Pose2D& pose) {
  if (!sim_) return common::fail("wrong_state", "place() needs a configured robot (state " + std::string(to_string(state())) + ")");
  return sim_->place(sim::Pose{pose.x_m, pose.y_m, pose.heading_rad});
}

void SimRobot::set_noise_scale(double scale) {
  options_.noise_scale = scale;
  if (sim_) sim_->set_noise_scale(scale);
}

void SimRobot::reseed(std::uint64_t seed) {
  seed_ = seed;
  if (sim_) {
    sim_->reseed(seed);
    // Same seed, same readings (SimControl): the battery too, so a run of an
    // experiment does not depend on how long the runs before it drove, and a
    // long campaign in one daemon never meets the [power] critical level.
    sim_->set_battery_charge(options_.battery.initial_charge_fraction);
  }
}

}  // namespace hal
