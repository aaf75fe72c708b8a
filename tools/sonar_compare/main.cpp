// sonar-compare: how often the simulator's sonars read their maximum range,
// and what they read near a wall, against a real robot's (issue 34).
//
// The real data: the UCI wall-following set (Freire et al. 2009): a
// SCITOS-G5 with 24 ultrasonic rangers 15 deg apart (US1 ahead, numbered
// clockwise) following the walls of a room clockwise (the wall on its left),
// sampled at 9 Hz, readings capped at 5 m. Its room is not described, so
// the simulated robot follows the walls of a plain rectangular room at about
// the real robot's distance from the wall: what the comparison can tell is
// how the two sensor models behave along walls and at corners, not the
// clutter of the real room.
//
// The simulated body: a 0.29 m radius disc (the SCITOS-G5's size) with the
// same 24 sensor directions, cone half angle 15 deg, 0.1 - 5 m. The
// simulator holds at most 16 sonars, and its physics does not depend on the
// sensor noise, so two simulations drive the same path with the same seed,
// one with the odd and one with the even sensors (each ping interval
// doubled to 20 ms, so every sensor refreshes every 240 ms as with 24
// in turn); the sensors of one simulation fire in turn, 30 deg apart.
//
//   sonar-compare --data /work/shared/data/wallfollow/sensor_readings_24.data
//   sonar-compare --data FILE --seconds 600 --seed 2 --width 5 --depth 4

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sim/route.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

constexpr std::size_t kSensors = 24;
constexpr double kMaxRange_m = 5.0;
// The real readings at "max" scatter a little above 5 m (5.000 - 5.087);
// anything from here on counts as no echo.
constexpr double kAtMax_m = 4.99;
// US19 (index 18) points left, at the wall being followed.
constexpr std::size_t kLeft = 18;

using Sample = std::array<double, kSensors>;

std::vector<Sample> read_real(const std::string& path, std::string& error) {
  std::vector<Sample> out;
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open";
    return out;
  }
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::stringstream ss(line);
    Sample s{};
    std::string cell;
    for (std::size_t i = 0; i < kSensors; ++i) {
      if (!std::getline(ss, cell, ',')) {
        error = path + ":" + std::to_string(line_no) + ": expected 24 readings and a class";
        return {};
      }
      try {
        s[i] = std::stod(cell);
      } catch (const std::exception&) {
        error = path + ":" + std::to_string(line_no) + ": reading " + std::to_string(i + 1) + " is not a number: '" + cell + "'";
        return {};
      }
    }
    out.push_back(s);
  }
  if (out.empty()) error = path + ": no readings";
  return out;
}

// A rectangular room [0, width] x [0, depth] and a clockwise loop `offset`
// from its walls (the wall on the robot's left), corners rounded at `turn`.
sim::World room(double width, double depth, double offset, double turn, int laps) {
  sim::World w;
  w.name = "wallfollow-room";
  w.walls = {{{0, 0}, {0, depth}}, {{0, depth}, {width, depth}}, {{width, depth}, {width, 0}}, {{width, 0}, {0, 0}}};
  const double x0 = offset, x1 = width - offset, y0 = offset, y1 = depth - offset;
  // Corner centres of the rounded rectangle, visited clockwise from the
  // north-west; the robot starts on the west side heading north.
  const std::array<sim::Vec2, 4> centres{{{x0 + turn, y1 - turn}, {x1 - turn, y1 - turn}, {x1 - turn, y0 + turn}, {x0 + turn, y0 + turn}}};
  const std::array<double, 4> from_deg{180.0, 90.0, 0.0, -90.0};  // arc start angle at each corner, clockwise 90 deg
  const sim::Vec2 start{x0, (y0 + y1) / 2.0};
  std::vector<sim::Vec2> route{start};
  for (std::size_t c = 0; c < 4; ++c) {
    for (int k = 0; k <= 6; ++k) {
      const double a = sim::deg_to_rad(from_deg[c] - 15.0 * k);
      route.push_back(centres[c] + turn * sim::unit(a));
    }
  }
  route.push_back(start);  // closed: the first point again
  w.route = route;
  w.starts = {{start.x, start.y, sim::kPi / 2.0}};
  w.goal = {start, 0.3};
  w.laps = laps;
  return w;
}

sim::BodySpec half_body(std::size_t parity) {
  sim::BodySpec b;
  b.body_radius_m = 0.29;
  b.wheel_base_m = 0.45;
  b.sonar_ping_interval_s = 0.02;
  b.sonars.clear();
  for (std::size_t k = parity; k < kSensors; k += 2) {
    // USk+1 at 15 k deg clockwise of ahead: CCW angle -15 k.
    b.sonars.push_back(sim::SonarSpec{-15.0 * static_cast<double>(k), 15.0, 0.10, kMaxRange_m});
  }
  return b;
}

struct SimRun {
  std::vector<Sample> samples;
  std::string error;
};

SimRun run_sim(const sim::World& world, const sim::SimOptions& options, std::uint64_t seed, double seconds) {
  SimRun out;
  std::array<std::optional<sim::Simulation>, 2> sims;
  for (std::size_t p = 0; p < 2; ++p) {
    auto s = sim::Simulation::create(world, half_body(p), options, seed);
    if (!s) {
      out.error = s.error().message;
      return out;
    }
    sims[p].emplace(std::move(s).value());
    sims[p]->set_motor_power(true);
  }
  sim::FollowerOptions fo;
  fo.speed_m_s = 0.3;
  sim::RouteFollower follower(world, fo);
  follower.reset(world.starts[0]);
  const sim::BodySpec body = half_body(0);
  const double control_s = 0.05;
  const double sample_s = 1.0 / 9.0;  // the real set's rate
  double next_sample = sample_s;
  for (long tick = 1; tick * control_s <= seconds && !follower.finished(); ++tick) {
    const sim::Pose& pose = sims[0]->pose();
    const auto wheels = sim::wheel_speeds(follower.update(pose), body.wheel_radius_m, body.wheel_base_m);
    for (auto& s : sims) {
      s->set_wheel_setpoints(wheels[0], wheels[1]);
      s->advance_to(common::from_seconds(tick * control_s));
    }
    if (sims[0]->sensors().estop) {
      out.error = "the simulated robot hit a wall";
      return out;
    }
    while (next_sample <= tick * control_s) {
      Sample z{};
      for (std::size_t k = 0; k < kSensors; ++k) z[k] = sims[k % 2]->sensors().sonar_range_m[k / 2];
      out.samples.push_back(z);
      next_sample += sample_s;
    }
  }
  return out;
}

double at_max_fraction(const std::vector<Sample>& s, std::size_t k) {
  std::size_t n = 0;
  for (const auto& z : s) n += z[k] >= kAtMax_m ? 1 : 0;
  return s.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(s.size());
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::round(q * static_cast<double>(v.size() - 1)));
  return v[i];
}

// Near a wall: samples whose left sensor (US19, the wall's normal when the
// robot runs parallel to it) reads within [0.3, 1.2] m. For the sensors
// `offset` x 15 deg ahead of and behind it, the fraction at max and the
// quartiles of reading / (left reading / cos(angle)) when they have an echo:
// 1 is what a straight wall seen along the axis gives.
struct NearWall {
  std::size_t samples = 0;
  double at_max = 0.0;
  double q25 = 0.0, q50 = 0.0, q75 = 0.0;
};

NearWall near_wall(const std::vector<Sample>& s, int offset) {
  NearWall out;
  std::vector<double> ratio;
  std::size_t at_max = 0;
  const double c = std::cos(sim::deg_to_rad(15.0 * offset));
  for (const auto& z : s) {
    const double d = z[kLeft];
    if (d < 0.3 || d > 1.2) continue;
    for (int sign : {-1, 1}) {
      const auto k = static_cast<std::size_t>(static_cast<int>(kLeft) + sign * offset);
      ++out.samples;
      if (z[k] >= kAtMax_m) ++at_max;
      else ratio.push_back(z[k] / (d / c));
    }
  }
  if (out.samples == 0) return out;
  out.at_max = static_cast<double>(at_max) / static_cast<double>(out.samples);
  out.q25 = quantile(ratio, 0.25);
  out.q50 = quantile(ratio, 0.5);
  out.q75 = quantile(ratio, 0.75);
  return out;
}

double overall(const std::vector<Sample>& s) {
  double sum = 0.0;
  for (std::size_t k = 0; k < kSensors; ++k) sum += at_max_fraction(s, k);
  return sum / kSensors;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"sonar-compare: simulated sonar readings following walls against the real wall-following data"};
  std::string data = "/work/shared/data/wallfollow/sensor_readings_24.data";
  double seconds = 600.0;
  std::uint64_t seed = 1;
  double width = 5.0, depth = 4.0, offset = 0.95;
  double critical = sim::EchoOptions{}.critical_angle_deg;
  double crosstalk = sim::kRealisticCrosstalkProbability;
  double edge = sim::EchoOptions{}.edge_range_m;
  app.add_option("--data", data, "the real readings: sensor_readings_24.data (24 numbers and a class per line)");
  app.add_option("--seconds", seconds, "simulated driving time [s]")->check(CLI::Range(10.0, 36000.0));
  app.add_option("--seed", seed, "simulator seed");
  app.add_option("--width", width, "room width (x) [m]")->check(CLI::Range(2.5, 50.0));
  app.add_option("--depth", depth, "room depth (y) [m]")->check(CLI::Range(2.5, 50.0));
  app.add_option("--offset", offset, "the loop's distance from the walls, robot centre [m]")->check(CLI::Range(0.5, 1.2));
  app.add_option("--critical-angle", critical, "realistic column: echo critical angle [deg]")->check(CLI::Range(1.0, 89.0));
  app.add_option("--crosstalk", crosstalk, "realistic column: cross-talk probability")->check(CLI::Range(0.0, 1.0));
  app.add_option("--edge-range", edge, "realistic column: edge echo range [m]")->check(CLI::Range(0.0, 10.0));
  CLI11_PARSE(app, argc, argv);
  if (2.0 * offset + 1.0 > std::min(width, depth)) {
    std::cerr << "sonar-compare: --offset " << offset << " m leaves no room for the loop's corners in a " << width << " x "
              << depth << " m room\n";
    return 2;
  }

  std::string error;
  const auto real = read_real(data, error);
  if (!error.empty()) {
    std::cerr << "sonar-compare: " << error << "\n";
    return 2;
  }
  const double loop_m = 2.0 * (width + depth - 4.0 * offset);
  const sim::World world = room(width, depth, offset, 0.6, static_cast<int>(std::ceil(seconds * 0.3 / loop_m)) + 1);
  sim::SimOptions plain;  // the current model, noise scale 1
  sim::SimOptions realistic;
  sim::make_realistic(realistic);
  realistic.echo.critical_angle_deg = critical;
  realistic.echo.crosstalk_probability = crosstalk;
  realistic.echo.edge_range_m = edge;
  const SimRun a = run_sim(world, plain, seed, seconds);
  const SimRun b = run_sim(world, realistic, seed, seconds);
  for (const SimRun* r : {&a, &b}) {
    if (!r->error.empty()) {
      std::cerr << "sonar-compare: " << r->error << "\n";
      return 1;
    }
  }

  std::printf("real: %s, %zu samples. simulated: %.1f x %.1f m room, loop %.2f m from the walls, 0.3 m/s, seed %llu, "
              "%zu samples each (9 Hz)\n",
              data.c_str(), real.size(), width, depth, offset, static_cast<unsigned long long>(seed), a.samples.size());
  std::printf("realistic: critical angle %.1f deg, edge range %.2f m, cross-talk %.3f\n\n", critical, edge, crosstalk);
  std::printf("readings at max range (>= %.2f m), per sensor, %%\n\n", kAtMax_m);
  std::printf("| sensor | bearing (deg, CW from ahead) | real | sim current | sim realistic |\n|---|---|---|---|---|\n");
  for (std::size_t k = 0; k < kSensors; ++k) {
    std::printf("| US%zu | %zu | %.1f | %.1f | %.1f |\n", k + 1, 15 * k, 100.0 * at_max_fraction(real, k),
                100.0 * at_max_fraction(a.samples, k), 100.0 * at_max_fraction(b.samples, k));
  }
  std::printf("| all | | %.1f | %.1f | %.1f |\n\n", 100.0 * overall(real), 100.0 * overall(a.samples),
              100.0 * overall(b.samples));
  std::printf("near the followed wall (US19, pointing left, reads 0.3 - 1.2 m): the sensors n x 15 deg ahead of and behind "
              "it;\nratio = reading / (US19 / cos(n x 15 deg)), quartiles over readings with an echo\n\n");
  std::printf("| off the normal | real: n, at max %%, ratio q25/q50/q75 | sim current | sim realistic |\n|---|---|---|---|\n");
  for (int n = 1; n <= 4; ++n) {
    std::printf("| %d deg |", 15 * n);
    for (const auto* s : {&real, &a.samples, &b.samples}) {
      const NearWall w = near_wall(*s, n);
      std::printf(" %zu, %.1f, %.2f/%.2f/%.2f |", w.samples, 100.0 * w.at_max, w.q25, w.q50, w.q75);
    }
    std::printf("\n");
  }
  return 0;
}
