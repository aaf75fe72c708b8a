// battery-endurance: how long the paper's robot navigates on one charge.
// The simulated robot (hal::SimRobot, the simulator's battery model) drives
// its world's route autonomously with the pure-pursuit route follower, at
// the control rate on the simulated clock; at the goal it turns round and
// drives the route back to its start, and so on, until obms's [power] rules
// (obms::PowerMonitor, the same code the daemon runs) reach the critical
// level. Writes the discharge curve as CSV (one row every --every seconds)
// and prints a summary.
//   battery-endurance --world etc/worlds/corridor.json --csv curve.csv

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "common/clock.hpp"
#include "common/version.hpp"
#include "hal/robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "obms/control/power_monitor.hpp"
#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

// The same corridor driven the other way: the route reversed, its goal at
// the route's first waypoint.
sim::World reversed(const sim::World& w) {
  sim::World r = w;
  std::reverse(r.route.begin(), r.route.end());
  r.goal.centre = w.route.front();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Drives the simulated robot's route back and forth until the battery's critical level"};
  app.set_version_flag("--version", common::version_line("battery-endurance"));
  std::string world_path;
  std::string csv_path;
  double rate_hz = 20.0;
  double every_s = 10.0;
  double max_hours = 10.0;
  double speed_m_s = 0.35;
  std::uint64_t seed = 1;
  obms::PowerConfig power;
  app.add_option("--world", world_path, "world file (etc/worlds/*.json)")->required();
  app.add_option("--csv", csv_path, "write the discharge curve here");
  app.add_option("--rate-hz", rate_hz, "control rate [Hz]")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--every", every_s, "CSV row interval [s]")->check(CLI::PositiveNumber);
  app.add_option("--max-hours", max_hours, "give up after this long [h]")->check(CLI::PositiveNumber);
  app.add_option("--speed", speed_m_s, "cruise speed [m/s]")->check(CLI::Range(0.05, 0.6));
  app.add_option("--seed", seed, "noise seed");
  app.add_option("--critical", power.critical_fraction, "[power] critical_fraction")->check(CLI::Range(0.0, 1.0));
  app.add_option("--warning", power.warning_fraction, "[power] warning_fraction")->check(CLI::Range(0.0, 1.0));
  CLI11_PARSE(app, argc, argv);

  const hal::RobotDescription description;
  auto world = sim::load_world(world_path, sim::WorldCheck{description.body_radius_m});
  if (!world) {
    std::cerr << "battery-endurance: " << world.error().message << "\n";
    return 2;
  }
  const sim::World back = reversed(*world);
  const sim::SimOptions options;
  hal::SimRobot robot(*world, description, options, seed, 0);
  for (auto step : {&hal::Robot::configure, &hal::Robot::activate}) {
    if (auto r = (robot.*step)(); !r) {
      std::cerr << "battery-endurance: " << r.error().message << "\n";
      return 2;
    }
  }
  std::ofstream csv;
  if (!csv_path.empty()) {
    csv.open(csv_path);
    if (!csv) {
      std::cerr << "battery-endurance: cannot write " << csv_path << "\n";
      return 2;
    }
    csv << "t_s,voltage_v,current_a,charge,temperature_c,level,remaining_s,distance_m,legs\n";
  }

  sim::FollowerOptions follow;
  follow.speed_m_s = speed_m_s;
  sim::RouteFollower out_follower(*world, follow);
  sim::RouteFollower back_follower(back, follow);
  bool outbound = true;
  sim::RouteFollower* follower = &out_follower;
  follower->reset(world->starts[0]);

  obms::PowerMonitor monitor(power);
  common::SimClock clock;
  const common::Duration period = common::from_seconds(1.0 / rate_hz);
  const auto every = common::from_seconds(every_s);
  common::Duration next_row{0};
  hal::SensorFrame frame;
  double distance_m = 0.0;
  double energy_wh = 0.0;
  long legs = 0;
  long collisions = 0;
  std::optional<double> warning_at_s;
  std::optional<double> first_estimate_s;  // remaining_s one minute in, against what happened
  sim::Pose last{};
  bool have_last = false;
  for (;;) {
    if (robot.read(clock.now(), frame) != hal::Status::ok) {
      std::cerr << "battery-endurance: read failed\n";
      return 1;
    }
    const double t_s = common::to_seconds(frame.t);
    monitor.update(frame.battery, frame.t);
    const obms::PowerStatus& p = monitor.status();
    if (p.level == obms::PowerLevel::warning && !warning_at_s) warning_at_s = t_s;
    if (!first_estimate_s && t_s >= 120.0 && p.remaining_s) first_estimate_s = *p.remaining_s + t_s;
    const sim::Pose pose{frame.truth->x_m, frame.truth->y_m, frame.truth->heading_rad};
    if (have_last) distance_m += std::hypot(pose.x_m - last.x_m, pose.y_m - last.y_m);
    last = pose;
    have_last = true;
    energy_wh += frame.battery.voltage_v * frame.battery.current_a * common::to_seconds(period) / 3600.0;
    if (frame.t >= next_row || p.level == obms::PowerLevel::critical) {
      next_row += every;
      if (csv) {
        char row[256];
        std::snprintf(row, sizeof row, "%.1f,%.4f,%.4f,%.5f,%.3f,%s,%s,%.2f,%ld\n", t_s, frame.battery.voltage_v,
                      frame.battery.current_a, frame.battery.charge_fraction, frame.battery.temperature_c.value_or(0.0),
                      obms::to_string(p.level),
                      p.remaining_s ? std::to_string(*p.remaining_s).c_str() : "", distance_m, legs);
        csv << row;
      }
    }
    if (p.level == obms::PowerLevel::critical || p.level == obms::PowerLevel::fault) break;
    if (t_s > max_hours * 3600.0) {
      std::cerr << "battery-endurance: still above critical after " << max_hours << " h\n";
      return 1;
    }
    if (frame.estop) {
      // A collision would stop a real robot; count it, free the robot, go on.
      ++collisions;
      (void)robot.reset_emergency_stop();
    }
    if (follower->finished()) {
      // Turn round at the end: the other direction's follower from here.
      ++legs;
      outbound = !outbound;
      follower = outbound ? &out_follower : &back_follower;
      follower->reset(pose);
    }
    const sim::Twist twist = follower->update(pose);
    const auto wheels = sim::wheel_speeds(twist, description.wheel_radius_m, description.wheel_base_m);
    if (robot.write({wheels[0], wheels[1]}) != hal::Status::ok) {
      std::cerr << "battery-endurance: write failed\n";
      return 1;
    }
    clock.advance(period);
  }
  (void)robot.deactivate();
  const double t_s = common::to_seconds(frame.t);
  const auto& b = robot.simulation()->battery();
  std::printf("world '%s': %.1f min of navigation until the critical level (%.0f %%)\n", world->name.c_str(),
              t_s / 60.0, power.critical_fraction * 100.0);
  std::printf("  pack: LiFePO4 %uS, %.2f A h, base load %.0f W; drawn %.3f A h, %.1f W h, mean power %.1f W\n",
              b.options().cells_in_series, b.options().capacity_ah, b.options().base_load_w, b.reading().drawn_ah,
              energy_wh, energy_wh / (t_s / 3600.0));
  std::printf("  voltage now %.2f V, temperature %.1f degC, distance %.0f m, %ld legs, %ld collisions\n",
              frame.battery.voltage_v, frame.battery.temperature_c.value_or(0.0), distance_m, legs, collisions);
  if (warning_at_s) std::printf("  warning level (%.0f %%) at %.1f min\n", power.warning_fraction * 100.0, *warning_at_s / 60.0);
  if (first_estimate_s)
    std::printf("  the estimate at 2 min said critical at %.1f min (it came at %.1f min)\n", *first_estimate_s / 60.0,
                t_s / 60.0);
  return 0;
}
