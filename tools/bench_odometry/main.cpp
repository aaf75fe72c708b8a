// bench-odometry: how far obms's odometry (obms/control/odometry.hpp) drifts
// from the simulator's ground truth (issue 13). Drives the simulated robot
// through the HAL (hal::SimRobot, 20 Hz on a simulated clock) along its
// world's route with a pure-pursuit operator, feeds every frame to two
// estimators, encoders alone and encoders + compass, and reports the
// position error at the end and its worst along the way, as a percentage of
// the distance travelled.
//
// The simulated wheels can differ from the nominal geometry the estimate
// uses (sim/README.md, [hal.sim.wheel_error]): unequal radii and an
// uncertain wheel base, UMBmark's two systematic errors. Without them encoder
// odometry errs only by tick quantisation, which says nothing about a real
// robot; the defaults (+0.2 % / -0.2 % radii, +1 % base) are a plain,
// uncalibrated robot.
// With --friction MU the wheels also slip beyond the traction limit
// (sim/README.md, "Wheels that slip"): two more rows with that floor, and
// the share of the time a wheel slipped.
//   bench-odometry                                  # figure-8, one lap, then 100 m
//   bench-odometry --friction 0.2 --speed 0.6       # slip on a smooth floor, driven faster
//   bench-odometry --world etc/worlds/figure8.json --distance-m 100 --max-drift-percent 2

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "obms/control/odometry.hpp"
#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

struct Drift {
  double final_m = 0.0;        // |estimate - truth| at the end
  double worst_m = 0.0;        // the largest along the way
  double final_heading_deg = 0.0;
};

struct RunResult {
  bool ok = false;
  std::string error;
  double distance_m = 0.0;     // truth path length
  double seconds = 0.0;
  int laps = 0;
  bool finished = false;
  Drift encoders;
  Drift fused;
  double slip_fraction = 0.0;  // share of the physics substeps with a wheel slipping
};

double heading_error_deg(double a_rad, double b_rad) {
  return std::abs(std::remainder(a_rad - b_rad, 2.0 * M_PI)) * 180.0 / M_PI;
}

void track(Drift& d, const obms::Odometry& odo, const hal::Pose2D& truth) {
  const auto& p = odo.pose();
  const double e = std::hypot(p.x_m - truth.x_m, p.y_m - truth.y_m);
  d.final_m = e;
  d.worst_m = std::max(d.worst_m, e);
  d.final_heading_deg = heading_error_deg(p.heading_rad, truth.heading_rad);
}

RunResult run(sim::World world, const sim::SimOptions& options, std::uint64_t seed, double distance_m,
              double tau_s, double speed_m_s) {
  RunResult out;
  const hal::RobotDescription description;
  const double rate_hz = 20.0;
  if (distance_m > 0.0) {
    // Enough laps of the route for the distance (a lap's length from its waypoints).
    double lap_m = 0.0;
    for (std::size_t i = 1; i < world.route.size(); ++i) {
      lap_m += std::hypot(world.route[i].x - world.route[i - 1].x, world.route[i].y - world.route[i - 1].y);
    }
    if (lap_m <= 0.0) {
      out.error = "the world's route has no length";
      return out;
    }
    world.laps = static_cast<int>(std::ceil(distance_m / lap_m));
  }
  out.laps = world.laps;
  hal::SimRobot robot(world, description, options, seed, 0);
  for (auto step : {&hal::Robot::configure, &hal::Robot::activate}) {
    if (auto r = (robot.*step)(); !r) {
      out.error = r.error().message;
      return out;
    }
  }
  obms::OdometryOptions encoders_only;
  encoders_only.fuse_compass = false;
  obms::OdometryOptions fused;
  fused.compass_time_constant_s = tau_s;
  obms::Odometry odo_encoders(description, encoders_only);
  obms::Odometry odo_fused(description, fused);
  const sim::Pose start = world.starts[0];
  // Both start from the truth, as a user resets the estimate at a known
  // place (PROTOCOL.md odometry_reset): the drift is what accrues after.
  for (obms::Odometry* o : {&odo_encoders, &odo_fused}) o->reset({start.x_m, start.y_m, start.heading_rad});

  sim::FollowerOptions follow;
  follow.speed_m_s = speed_m_s;
  sim::RouteFollower follower(world, follow);
  follower.reset(start);
  common::SimClock clock;
  const common::Duration period = common::from_seconds(1.0 / rate_hz);
  hal::SensorFrame frame;
  hal::Pose2D last{start.x_m, start.y_m, start.heading_rad};
  // A bound, not a target: 0.35 m/s cruise covers the distance in well under this.
  const long max_ticks = static_cast<long>((60.0 + 10.0 * std::max(distance_m, 15.0)) * rate_hz);
  for (long tick = 0; tick < max_ticks; ++tick) {
    if (robot.read(clock.now(), frame) != hal::Status::ok || !frame.truth) {
      out.error = "the simulated robot could not be read";
      return out;
    }
    const hal::Pose2D truth = *frame.truth;
    out.distance_m += std::hypot(truth.x_m - last.x_m, truth.y_m - last.y_m);
    last = truth;
    odo_encoders.update(frame);
    odo_fused.update(frame);
    track(out.encoders, odo_encoders, truth);
    track(out.fused, odo_fused, truth);
    if (frame.estop) {
      out.error = "the robot hit something (estop) at t = " + std::to_string(common::to_seconds(frame.t)) + " s";
      return out;
    }
    const sim::Twist twist = follower.update({truth.x_m, truth.y_m, truth.heading_rad});
    const auto wheels = sim::wheel_speeds(twist, description.wheel_radius_m, description.wheel_base_m);
    if (robot.write({wheels[0], wheels[1]}) != hal::Status::ok) {
      out.error = "the simulated robot refused a command";
      return out;
    }
    if (follower.finished() && std::abs(frame.wheel_speed_rad_s[0]) < 0.05 &&
        std::abs(frame.wheel_speed_rad_s[1]) < 0.05) {
      out.finished = true;
      break;
    }
    clock.advance(period);
  }
  out.seconds = common::to_seconds(frame.t);
  if (const sim::Simulation* s = robot.simulation(); s != nullptr && s->time().count() > 0)
    out.slip_fraction = static_cast<double>(s->slip_substeps()) * common::to_seconds(s->substep()) / common::to_seconds(s->time());
  out.ok = true;
  return out;
}

void print_row(const char* label, const RunResult& r) {
  auto pct = [&r](double m) { return r.distance_m > 0.0 ? 100.0 * m / r.distance_m : 0.0; };
  std::printf("%-26s %4d %8.1f %7.1f | %8.3f %6.2f %6.2f %6.1f | %8.3f %6.2f %6.2f %6.1f\n", label, r.laps,
              r.distance_m, r.seconds, r.encoders.final_m, pct(r.encoders.final_m), pct(r.encoders.worst_m),
              r.encoders.final_heading_deg, r.fused.final_m, pct(r.fused.final_m), pct(r.fused.worst_m),
              r.fused.final_heading_deg);
  if (r.slip_fraction > 0.0) std::printf("  (a wheel slipped %.2f %% of the time)\n", 100.0 * r.slip_fraction);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Drift of obms's odometry against the simulator's ground truth (encoders alone, encoders + compass)"};
  app.set_version_flag("--version", common::version_line("bench-odometry"));
  std::string world_path = "etc/worlds/figure8.json";
  double distance_m = 100.0;
  std::uint64_t seed = 1;
  double left_error = 0.002;
  double right_error = -0.002;
  double base_error = 0.01;
  double tau_s = 2.0;
  double max_drift_percent = 0.0;
  std::string noise = "on";
  double friction = 0.0;
  double speed_m_s = 0.35;
  app.add_option("--world", world_path, "world file; its route is driven (default etc/worlds/figure8.json)");
  app.add_option("--distance-m", distance_m, "after the world's own laps, a second run of at least this many metres "
                                              "(0 = only the world's laps)")
      ->check(CLI::Range(0.0, 10000.0));
  app.add_option("--seed", seed, "noise seed");
  app.add_option("--left-radius-error", left_error, "true left wheel radius = nominal x (1 + this)")
      ->check(CLI::Range(-0.2, 0.2));
  app.add_option("--right-radius-error", right_error, "true right wheel radius = nominal x (1 + this)")
      ->check(CLI::Range(-0.2, 0.2));
  app.add_option("--base-error", base_error, "true wheel base = nominal x (1 + this)")->check(CLI::Range(-0.2, 0.2));
  app.add_option("--compass-tau-s", tau_s, "the fused estimate's compass time constant [s]")
      ->check(CLI::PositiveNumber);
  app.add_option("--noise", noise, "sensor noise on|off (compass noise 1 deg at on)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--friction", friction,
                 "tyre friction coefficient of the floor for two more rows with wheel slip (0 = none; realistic: 0.2)")
      ->check(CLI::Range(0.0, 2.0));
  app.add_option("--speed", speed_m_s, "the operator's cruise speed [m/s] (default 0.35)")->check(CLI::Range(0.05, 0.8));
  app.add_option("--max-drift-percent", max_drift_percent,
                 "exit 1 when the fused final drift of any run exceeds this percentage of the distance (0 = report only)")
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  const hal::RobotDescription description;
  auto world = sim::load_world(world_path, sim::WorldCheck{description.body_radius_m});
  if (!world) {
    std::cerr << "bench-odometry: " << world.error().message << "\n";
    return 2;
  }
  sim::SimOptions options;
  options.noise_scale = noise == "on" ? 1.0 : 0.0;
  options.wheel_error = {left_error, right_error, base_error};
  sim::SimOptions exact = options;
  exact.wheel_error = {};
  sim::SimOptions slip = options;
  slip.traction.friction_coefficient = friction;

  std::printf("world '%s', seed %llu, noise %s, compass tau %.1f s; wheel error: left %+.2f %%, right %+.2f %%, "
              "base %+.2f %%; speed %.2f m/s; floor friction %s\n\n",
              world->name.c_str(), static_cast<unsigned long long>(seed), noise.c_str(), tau_s, 100.0 * left_error,
              100.0 * right_error, 100.0 * base_error, speed_m_s,
              friction > 0.0 ? std::to_string(friction).substr(0, 4).c_str() : "unlimited (no slip)");
  std::printf("%-26s %4s %8s %7s | %-29s | %-29s\n", "", "", "", "", "encoders alone", "encoders + compass");
  std::printf("%-26s %4s %8s %7s | %8s %6s %6s %6s | %8s %6s %6s %6s\n", "run", "laps", "dist[m]", "t[s]", "final[m]",
              "final%", "worst%", "hd[deg]", "final[m]", "final%", "worst%", "hd[deg]");
  struct Case {
    const char* label;
    const sim::SimOptions* opts;
    double distance_m;
  };
  std::vector<Case> cases = {{"world laps, wheel error", &options, 0.0}, {"world laps, exact wheels", &exact, 0.0}};
  if (friction > 0.0) cases.push_back({"world laps, error + slip", &slip, 0.0});
  if (distance_m > 0.0) {
    cases.push_back({"distance, wheel error", &options, distance_m});
    cases.push_back({"distance, exact wheels", &exact, distance_m});
    if (friction > 0.0) cases.push_back({"distance, error + slip", &slip, distance_m});
  }
  bool failed = false;
  for (const Case& c : cases) {
    const RunResult r = run(*world, *c.opts, seed, c.distance_m, tau_s, speed_m_s);
    if (!r.ok) {
      std::fprintf(stderr, "bench-odometry: %s: %s\n", c.label, r.error.c_str());
      return 1;
    }
    print_row(c.label, r);
    if (!r.finished) std::printf("  (the route was not finished within the time bound)\n");
    if (max_drift_percent > 0.0 && 100.0 * r.fused.final_m / r.distance_m > max_drift_percent) failed = true;
  }
  std::printf("\nfinal%% / worst%%: position error at the end / its largest along the way, in %% of the distance "
              "travelled;\nhd: heading error at the end. Both estimates start at the true pose.\n");
  if (failed) {
    std::printf("FAIL: the fused drift exceeds %.2f %% of the distance\n", max_drift_percent);
    return 1;
  }
  return 0;
}
