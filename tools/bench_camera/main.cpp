// bench-camera: what the simulated pinhole camera (sim/camera.hpp) costs.
// Renders --frames images along the world's route (poses spread evenly on
// it, facing along it) and prints the mean and the worst wall time per
// frame, and what that is per simulated second at --rate-hz frames a
// second. Timing claims belong here, not in the unit tests.
//   bench-camera --world etc/worlds/corridor.json --frames 2000

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "sim/camera.hpp"
#include "sim/world.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Measures the simulated camera's rendering cost per frame"};
  app.set_version_flag("--version", common::version_line("bench-camera"));
  std::string world_path;
  int frames = 2000;
  double rate_hz = 10.0;
  sim::CameraOptions o;
  app.add_option("--world", world_path, "world file (etc/worlds/*.json)")->required();
  app.add_option("--frames", frames, "frames to render")->check(CLI::Range(1, 10000000));
  app.add_option("--rate-hz", rate_hz, "camera frame rate the per-second figure assumes")->check(CLI::PositiveNumber);
  app.add_option("--width", o.width, "image width [px]")->check(CLI::Range(1, 4096));
  app.add_option("--height", o.height, "image height [px]")->check(CLI::Range(1, 4096));
  CLI11_PARSE(app, argc, argv);
  auto world = sim::load_world(world_path);
  if (!world) {
    std::cerr << "bench-camera: " << world.error().message << "\n";
    return 2;
  }
  const auto& route = world->route;
  sim::RgbImage img;
  double total_ms = 0.0, worst_ms = 0.0;
  std::uint64_t checksum = 0;
  for (int k = 0; k < frames; ++k) {
    // Pose k: along the route's segments, evenly.
    const double s = (route.size() - 1) * (k + 0.5) / frames;
    const std::size_t i = std::min(route.size() - 2, static_cast<std::size_t>(s));
    const double f = s - i;
    const sim::Vec2 a = route[i], b = route[i + 1];
    const sim::Pose pose{a.x + (b.x - a.x) * f, a.y + (b.y - a.y) * f, std::atan2(b.y - a.y, b.x - a.x)};
    const auto t0 = std::chrono::steady_clock::now();
    sim::render_camera(*world, pose, o, img);
    const auto t1 = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    total_ms += ms;
    worst_ms = std::max(worst_ms, ms);
    checksum += img.rgb[img.rgb.size() / 2];  // keeps the work observable
  }
  const double mean_ms = total_ms / frames;
  std::printf("world '%s', %ux%u, %d frames: mean %.3f ms per frame, worst %.3f ms; at %.0f Hz %.1f ms of wall time per "
              "simulated second (checksum %llu)\n",
              world->name.c_str(), o.width, o.height, frames, mean_ms, worst_ms, rate_hz, mean_ms * rate_hz,
              static_cast<unsigned long long>(checksum));
  return 0;
}
