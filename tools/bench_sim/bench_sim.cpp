// Simulation speed: simulated seconds per wall-clock second for one robot in
// the corridor world, driven at the default 20 Hz control rate with every
// sensor running (1 kHz physics and PID, 7 sonars pinged every 10 ms with
// noise, compass and caster every 10 ms). The counter sim_s_per_wall_s is the
// figure the issue asks for (target >= 1000); it is measured on wall-clock
// time (UseRealTime), so a loaded machine reads lower than its CPU time says.
//   build/bin/bench-sim --benchmark_min_time=2

#include <cmath>
#include <string>

#include <benchmark/benchmark.h>

#include "hal/sim/sim_robot.hpp"
#include "sim/route.hpp"
#include "sim/simulation.hpp"

namespace {

const std::string kCorridor = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";

// One iteration = one simulated second through sim::Simulation, with the
// route follower closing the loop at 20 Hz (the robot keeps driving down the
// corridor; it is placed back at the start when it reaches the goal).
void BM_SimulationSecond(benchmark::State& state) {
  auto world = sim::load_world(kCorridor);
  if (!world) {
    state.SkipWithError(world.error().message.c_str());
    return;
  }
  const sim::BodySpec body;
  auto s = sim::Simulation::create(*world, body, sim::SimOptions{}, 1);
  if (!s) {
    state.SkipWithError(s.error().message.c_str());
    return;
  }
  s->set_motor_power(true);
  sim::RouteFollower follower(*world);
  follower.reset(s->pose());
  const common::Duration period = common::from_seconds(0.05);
  common::Duration t{0};
  double checksum = 0.0;
  for (auto _ : state) {
    for (int tick = 0; tick < 20; ++tick) {
      t += period;
      s->advance_to(t);
      const auto& z = s->sensors();
      checksum += z.sonar_range_m[3] + z.compass_heading_deg;
      if (follower.finished() || z.estop) {
        (void)s->place(world->starts.front());
        follower.reset(s->pose());
      }
      const auto w = sim::wheel_speeds(follower.update(s->pose()), body.wheel_radius_m, body.wheel_base_m);
      s->set_wheel_setpoints(w[0], w[1]);
    }
  }
  benchmark::DoNotOptimize(checksum);
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimulationSecond)->Unit(benchmark::kMicrosecond)->UseRealTime();

// The same through the HAL: hal::SimRobot read()/write() at 20 Hz, as obms
// drives it.
void BM_SimRobotSecond(benchmark::State& state) {
  auto world = sim::load_world(kCorridor);
  if (!world) {
    state.SkipWithError(world.error().message.c_str());
    return;
  }
  const hal::RobotDescription description;
  hal::SimRobot robot(*world, description, sim::SimOptions{}, 1);
  if (!robot.configure() || !robot.activate()) {
    state.SkipWithError("configure/activate failed");
    return;
  }
  sim::RouteFollower follower(*world);
  follower.reset(world->starts.front());
  hal::SensorFrame frame;
  const common::Duration period = common::from_seconds(0.05);
  common::Duration t{0};
  for (auto _ : state) {
    for (int tick = 0; tick < 20; ++tick) {
      t += period;
      if (robot.read(t, frame) != hal::Status::ok) {
        state.SkipWithError("read failed");
        return;
      }
      const sim::Pose pose{frame.truth->x_m, frame.truth->y_m, frame.truth->heading_rad};
      if (follower.finished() || frame.estop) {
        (void)robot.place(hal::Pose2D{world->starts.front().x_m, world->starts.front().y_m, world->starts.front().heading_rad});
        follower.reset(world->starts.front());
      }
      const auto w = sim::wheel_speeds(follower.update(pose), description.wheel_radius_m, description.wheel_base_m);
      (void)robot.write({w[0], w[1]});
    }
  }
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimRobotSecond)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Cost of one sonar cone query over the corridor's walls (7 per 70 ms cycle).
void BM_SonarPing(benchmark::State& state) {
  auto world = sim::load_world(kCorridor);
  if (!world) {
    state.SkipWithError(world.error().message.c_str());
    return;
  }
  const sim::SonarSpec spec;
  double heading = 0.0;
  for (auto _ : state) {
    heading += 0.01;
    benchmark::DoNotOptimize(sim::exact_sonar_range(*world, {0.8, 2.0, heading}, 0.25, spec));
  }
}
BENCHMARK(BM_SonarPing);

}  // namespace

BENCHMARK_MAIN();
