// sim-probe: what the simulated robot's sensors read at one pose in a world.
//   sim-probe --world etc/worlds/corridor.json --pose 0.8,1.0,90 [--noise on|off] [--seed N]
// Prints one JSON object on stdout; errors go to stderr with a non-zero exit.

#include <cmath>
#include <cstdint>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/version.hpp"
#include "hal/robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

// Parses "X,Y,HEADING_DEG" (three finite numbers).
bool parse_pose(const std::string& text, double out[3]) {
  std::stringstream in(text);
  std::string part;
  int n = 0;
  while (std::getline(in, part, ',')) {
    if (n == 3) return false;
    try {
      std::size_t used = 0;
      out[n] = std::stod(part, &used);
      if (used != part.size() || !std::isfinite(out[n])) return false;
    } catch (const std::exception&) {
      return false;
    }
    ++n;
  }
  return n == 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Prints what the simulated robot's sensors read at one pose, as JSON"};
  app.set_version_flag("--version", common::version_line("sim-probe"));
  std::string world_path;
  std::string pose_text;
  std::string noise = "off";
  std::uint64_t seed = 1;
  app.add_option("--world", world_path, "world file (etc/worlds/*.json)")->required();
  app.add_option("--pose", pose_text, "X,Y,HEADING_DEG in metres and degrees (heading 0 along +x, CCW positive)")
      ->required();
  app.add_option("--noise", noise, "sensor noise: off = exact geometry (default), on = the default noise model")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--seed", seed, "noise seed (same seed, same reading)");
  CLI11_PARSE(app, argc, argv);

  try {
    double pose_in[3];
    if (!parse_pose(pose_text, pose_in)) {
      std::cerr << "sim-probe: --pose: expected X,Y,HEADING_DEG (three numbers), got '" << pose_text << "'\n";
      return 2;
    }
    const hal::RobotDescription description;
    const sim::BodySpec body = hal::to_body_spec(description);
    // The probe may be asked about any pose, so world loading checks only the
    // format here; the collision flag below says whether the pose is legal.
    auto world = sim::load_world(world_path, sim::WorldCheck{body.body_radius_m});
    if (!world) {
      std::cerr << "sim-probe: " << world.error().message << "\n";
      return 2;
    }
    const sim::Pose pose{pose_in[0], pose_in[1], sim::deg_to_rad(pose_in[2])};
    const bool collision = world->overlaps({pose.x_m, pose.y_m}, body.body_radius_m);

    sim::SimOptions options;
    options.noise_scale = noise == "on" ? 1.0 : 0.0;
    std::vector<double> ranges;
    std::uint8_t bumpers = 0;
    double compass_deg = sim::wrap_deg(pose_in[2]);
    if (!collision) {
      auto s = sim::Simulation::create(*world, body, options, seed);
      if (!s) {
        std::cerr << "sim-probe: " << s.error().message << "\n";
        return 2;
      }
      if (auto r = s->place(pose); !r) {
        std::cerr << "sim-probe: " << r.error().message << "\n";
        return 2;
      }
      for (std::size_t i = 0; i < body.sonars.size(); ++i) ranges.push_back(s->sensors().sonar_range_m[i]);
      bumpers = s->sensors().bumper_bits;
      compass_deg = s->sensors().compass_heading_deg;
    } else {
      // The body cannot stand here; report the exact geometry for inspection.
      for (const auto& spec : body.sonars) ranges.push_back(sim::exact_sonar_range(*world, pose, body.body_radius_m, spec));
      bumpers = sim::bumper_bits(*world, pose, body.body_radius_m, options.contact_margin_m, options.bumper_count);
    }

    nlohmann::json out;
    out["world"] = world->name;
    out["pose"] = {pose.x_m, pose.y_m, pose_in[2]};
    out["heading_deg"] = sim::wrap_deg(pose_in[2]);
    out["noise"] = noise == "on";
    out["seed"] = seed;
    out["sonar_m"] = ranges;
    std::vector<double> angles;
    for (const auto& spec : body.sonars) angles.push_back(spec.angle_deg);
    out["sonar_angles_deg"] = angles;
    out["sonar_half_angle_deg"] = body.sonars.empty() ? 0.0 : body.sonars.front().half_angle_deg;
    out["sonar_range_m"] = {body.sonars.empty() ? 0.0 : body.sonars.front().min_range_m,
                            body.sonars.empty() ? 0.0 : body.sonars.front().max_range_m};
    out["body_radius_m"] = body.body_radius_m;
    out["compass_deg"] = compass_deg;
    out["bumpers"] = bumpers;
    out["collision"] = collision;
    out["clearance_m"] = world->clearance({pose.x_m, pose.y_m}) - body.body_radius_m;
    std::cout << out.dump() << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "sim-probe: " << e.what() << "\n";
    return 1;
  }
}
