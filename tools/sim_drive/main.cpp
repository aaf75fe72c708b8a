// sim-drive: drives the simulated robot along its world's route through the
// HAL (hal::SimRobot, 20 Hz control loop on a simulated clock) with a
// pure-pursuit "operator", and prints what the sensors saw.
//   sim-drive --world etc/worlds/corridor.json --seconds 12 [--seed N] [--start I] [--noise on|off]

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting (std::string moves inlined from the system
// headers); the pragma must precede every include to cover them.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "common/clock.hpp"
#include "common/diff_drive.hpp"
#include "hal/robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Drives the simulated robot along a world's route and prints its sensor readings"};
  app.set_version_flag("--version", common::version_line("sim-drive"));
  std::string world_path;
  double seconds = 30.0;
  std::uint64_t seed = 1;
  std::size_t start = 0;
  std::string noise = "on";
  double rate_hz = 20.0;
  double print_every_s = 0.5;
  double speed_m_s = 0.35;
  app.add_option("--world", world_path, "world file (etc/worlds/*.json)")->required();
  app.add_option("--seconds", seconds, "simulated seconds to drive (stops early at the goal)")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "noise seed");
  app.add_option("--start", start, "index into the world's starts");
  app.add_option("--noise", noise, "sensor noise on|off")->check(CLI::IsMember({"on", "off"}));
  app.add_option("--rate-hz", rate_hz, "control loop rate [Hz]")->check(CLI::Range(1.0, 1000.0));
  app.add_option("--print-every", print_every_s, "table row interval [s]")->check(CLI::PositiveNumber);
  app.add_option("--speed", speed_m_s, "cruise speed [m/s]")->check(CLI::Range(0.05, 0.6));
  CLI11_PARSE(app, argc, argv);

  try {
    const hal::RobotDescription description;
    auto world = sim::load_world(world_path, sim::WorldCheck{description.body_radius_m});
    if (!world) {
      std::cerr << "sim-drive: " << world.error().message << "\n";
      return 2;
    }
    sim::SimOptions options;
    options.noise_scale = noise == "on" ? 1.0 : 0.0;
    hal::SimRobot robot(*world, description, options, seed, start);
    for (auto step : {&hal::Robot::configure, &hal::Robot::activate}) {
      if (auto r = (robot.*step)(); !r) {
        std::cerr << "sim-drive: " << r.error().message << "\n";
        return 2;
      }
    }

    sim::FollowerOptions follow;
    follow.speed_m_s = speed_m_s;
    sim::RouteFollower follower(*world, follow);
    sim::RunProgress progress(*world);
    const sim::Pose start_pose = world->starts[start];
    follower.reset(start_pose);
    progress.reset(start_pose);

    std::printf("world '%s', start %zu at (%.2f, %.2f, %.0f deg), %zu sonars at", world->name.c_str(), start,
                start_pose.x_m, start_pose.y_m, sim::rad_to_deg(start_pose.heading_rad), description.sonars.size());
    for (const auto& s : description.sonars) std::printf(" %+.0f", s.angle_deg);
    std::printf(" deg, noise %s, seed %llu, control %.0f Hz\n\n", noise.c_str(), static_cast<unsigned long long>(seed),
                rate_hz);
    std::printf("%6s %6s %6s %6s %5s %5s |", "t[s]", "x[m]", "y[m]", "hd[deg]", "v", "bump");
    for (const auto& s : description.sonars) std::printf(" s%+4.0f", s.angle_deg);
    std::printf("   (sonar [m], v = measured wheel speed mean [m/s])\n");

    common::SimClock clock;
    const common::Duration period = common::from_seconds(1.0 / rate_hz);
    const auto ticks = static_cast<long>(std::llround(seconds * rate_hz));
    const long print_ticks = std::max<long>(1, std::lround(print_every_s * rate_hz));
    hal::SensorFrame frame;
    double travelled_m = 0.0;
    double min_sonar_m = 1e9;
    double goal_time_s = -1.0;
    sim::Pose last = start_pose;
    bool estop_seen = false;
    long tick = 0;
    for (; tick <= ticks; ++tick) {
      if (robot.read(clock.now(), frame) != hal::Status::ok) {
        std::cerr << "sim-drive: read failed\n";
        return 1;
      }
      const sim::Pose pose{frame.truth->x_m, frame.truth->y_m, frame.truth->heading_rad};
      travelled_m += std::hypot(pose.x_m - last.x_m, pose.y_m - last.y_m);
      last = pose;
      for (std::size_t i = 0; i < frame.sonar_count; ++i) min_sonar_m = std::min(min_sonar_m, frame.sonar_range_m[i]);
      estop_seen = estop_seen || frame.estop;
      if (progress.update({pose.x_m, pose.y_m}) && goal_time_s < 0.0) goal_time_s = common::to_seconds(frame.t);

      const sim::Twist twist = frame.estop ? sim::Twist{} : follower.update(pose);
      const auto wheels = sim::wheel_speeds(twist, description.wheel_radius_m, description.wheel_base_m);
      if (robot.write({wheels[0], wheels[1]}) != hal::Status::ok) {
        std::cerr << "sim-drive: write failed\n";
        return 1;
      }

      const bool done = follower.finished() && std::abs(frame.wheel_speed_rad_s[0]) < 0.05 &&
                        std::abs(frame.wheel_speed_rad_s[1]) < 0.05;
      if (tick % print_ticks == 0 || done || tick == ticks) {
        const double v = common::diff_drive::body_twist(frame.wheel_speed_rad_s[0], frame.wheel_speed_rad_s[1],
                                                        {description.wheel_radius_m, description.wheel_base_m})
                             .linear_m_s;
        std::printf("%6.2f %6.2f %6.2f %7.1f %5.2f  0x%02x |", common::to_seconds(frame.t), pose.x_m, pose.y_m,
                    sim::rad_to_deg(pose.heading_rad), v, frame.bumper_bits);
        for (std::size_t i = 0; i < frame.sonar_count; ++i) std::printf(" %5.2f", frame.sonar_range_m[i]);
        std::printf("%s\n", frame.estop ? "  ESTOP" : "");
      }
      if (done) break;
      clock.advance(period);
    }
    (void)robot.deactivate();

    const sim::Simulation* simulation = robot.simulation();
    if (simulation == nullptr) return 1;
    const sim::Simulation& s = *simulation;
    std::printf("\nsummary: %.2f s simulated, travelled %.2f m, final pose (%.2f, %.2f, %.1f deg)\n",
                common::to_seconds(s.time()), travelled_m, s.pose().x_m, s.pose().y_m,
                sim::rad_to_deg(s.pose().heading_rad));
    std::printf("  route waypoints passed %zu/%zu, goal %s", progress.passed(), progress.required(),
                goal_time_s >= 0.0 ? "reached" : "not reached");
    if (goal_time_s >= 0.0) std::printf(" at t = %.2f s", goal_time_s);
    std::printf("\n  closest sonar reading %.2f m, clearance to obstacles now %.2f m, collisions %llu, estop %s\n",
                min_sonar_m, s.world().clearance({s.pose().x_m, s.pose().y_m}) - description.body_radius_m,
                static_cast<unsigned long long>(s.collision_count()), estop_seen ? "TRIPPED" : "never");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "sim-drive: " << e.what() << "\n";
    return 1;
  }
}
