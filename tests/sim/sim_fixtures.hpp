#pragma once
// Shared helpers for the simulator tests: small in-code worlds and a driver
// that advances simulated time in control-loop ticks.

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace simtest {

/// The committed worlds (etc/worlds/), with a trailing slash.
inline const std::string kWorlds = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/";

/// A 20 m x 20 m walled room centred on the origin, optional extra walls and
/// circles, the robot starting at `start`.
inline sim::World room(sim::Pose start = {0, 0, 0}, std::vector<sim::Segment> extra_walls = {},
                       std::vector<sim::Circle> circles = {}) {
  sim::World w;
  w.name = "room";
  w.walls = {{{-10, -10}, {10, -10}}, {{10, -10}, {10, 10}}, {{10, 10}, {-10, 10}}, {{-10, 10}, {-10, -10}}};
  for (const auto& s : extra_walls) w.walls.push_back(s);
  w.circles = std::move(circles);
  w.starts = {start};
  w.route = {{start.x_m, start.y_m}, {start.x_m + 1, start.y_m}};
  w.goal = {{start.x_m + 1, start.y_m}, 0.5};
  return w;
}

/// Noise off unless asked for.
inline sim::SimOptions exact() {
  sim::SimOptions o;
  o.noise_scale = 0.0;
  return o;
}

inline common::Duration at_s(double s) { return common::from_seconds(s); }

/// A simulation of `w` with the default body; a world the test got wrong
/// fails the test that made it.
inline sim::Simulation make(sim::World w, sim::SimOptions o = exact(), std::uint64_t seed = 1) {
  auto s = sim::Simulation::create(std::move(w), sim::BodySpec{}, o, seed);
  EXPECT_TRUE(s.ok()) << s.error().message;
  return std::move(s).value();
}

}  // namespace simtest
