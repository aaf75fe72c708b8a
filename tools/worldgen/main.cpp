// worldgen: writes a family of worlds (etc/worlds format) drawn from a seed,
// each checked before it is written (it loads, keeps the design rules, and
// the pure-pursuit route follower completes it from every start).
//   worldgen --family corridor --seed 7 --count 8 --out-dir etc/worlds/families/corridor --split 0.5
// Exit codes: 0 written, 2 bad command line or parameters, 3 a world never
// passed its checks, 4 the output could not be written. Nothing is written
// unless every world passed.

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <iostream>
#include <sstream>
#include <system_error>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "tools/worldgen/families.hpp"
#include "tools/worldgen/worldgen.hpp"

namespace {

struct RangeFlags {
  std::string name;  // "width"
  double min = 0.0;
  double max = 0.0;
  CLI::Option* min_opt = nullptr;
  CLI::Option* max_opt = nullptr;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Writes a seeded family of checked worlds (etc/worlds/README.md, \"Generated families\")"};
  app.set_version_flag("--version", common::version_line("worldgen"));
  std::string family;
  std::string out_dir;
  std::string seed_text = "1";
  int count = 8;
  double split = 0.0;
  double clearance = 0.4;
  int attempts = 100;
  double rotate_deg = 0.0;
  bool quiet = false;
  std::string families;
  for (const auto& f : worldgen::kFamilies) families += (families.empty() ? "" : ", ") + f;
  app.add_option("--family", family, "world family: " + families)->required();
  app.add_option("--out-dir", out_dir, "folder to write the worlds and manifest.json to (created)")->required();
  app.add_option("--seed", seed_text, "seed, a whole number >= 0 (same family, seed and parameters: byte-identical files)")->capture_default_str();
  app.add_option("--count", count, "number of worlds")->capture_default_str();
  auto* split_opt = app.add_option("--split", split, "fraction of the worlds written to train/, the rest to test/");
  app.add_option("--clearance", clearance, "[m] between the robot's edge and any obstacle along the route")->capture_default_str();
  app.add_option("--attempts", attempts, "draws per world before giving up")->capture_default_str();
  app.add_option("--rotate-deg", rotate_deg,
                 "[deg] turn every world about the origin, counter-clockwise: the same draws, another heading "
                 "(names end -rDEG)")
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress lines");
  std::vector<RangeFlags> ranges = {{"width"}, {"turn"}, {"obstacles"}, {"radius"}, {"length"}, {"clutter"}};
  const std::vector<std::string> help = {"corridor width [m]", "turn angle [deg]", "number of obstacles",
                                         "obstacle radius [m]", "room length [m]", "number of clutter items"};
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    auto& r = ranges[i];
    std::string users;
    for (const auto& f : worldgen::families_using(r.name)) users += (users.empty() ? "" : ", ") + f;
    r.min_opt = app.add_option("--" + r.name + "-min", r.min, "least " + help[i] + " (" + users + ")");
    r.max_opt = app.add_option("--" + r.name + "-max", r.max, "greatest " + help[i] + " (" + users + ")");
  }
  // The range defaults depend on the family: list them under the options.
  std::string footer = "Range defaults by family:";
  auto span = [](const worldgen::Range& r) {
    std::ostringstream o;
    o << r.min << "-" << r.max;
    return o.str();
  };
  for (const auto& f : worldgen::kFamilies) {
    const worldgen::Params d = worldgen::defaults_for(f);
    footer += "\n  " + f + ":";
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const auto users = worldgen::families_using(ranges[i].name);
      if (std::find(users.begin(), users.end(), f) == users.end()) continue;
      const worldgen::Range& r = ranges[i].name == "width"       ? d.width_m
                                 : ranges[i].name == "turn"      ? d.turn_deg
                                 : ranges[i].name == "obstacles" ? d.obstacles
                                 : ranges[i].name == "radius"    ? d.radius_m
                                 : ranges[i].name == "length"    ? d.length_m
                                                                 : d.clutter;
      footer += " --" + ranges[i].name + " " + span(r);
    }
  }
  footer += "\nExit codes: 0 written, 2 bad command line or parameters, 3 a world never passed its checks, 4 output not written.";
  app.footer(footer);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  }

  // Read by hand: CLI11 would wrap "-3" round to a huge unsigned seed.
  std::uint64_t seed = 0;
  const auto [end, ec] = std::from_chars(seed_text.data(), seed_text.data() + seed_text.size(), seed);
  if (ec != std::errc() || end != seed_text.data() + seed_text.size()) {
    std::cerr << "worldgen: --seed " << seed_text << ": expected a whole number in [0, 18446744073709551615]\n";
    return 2;
  }

  try {
    worldgen::Params p = worldgen::defaults_for(family);
    p.seed = seed;
    p.count = count;
    if (split_opt->count() > 0) p.split = split;
    p.clearance_m = clearance;
    p.attempts = attempts;
    p.rotate_deg = rotate_deg;
    // Family-dependent ranges: a flag the family does not use is a mistake.
    for (auto& r : ranges) {
      const auto users = worldgen::families_using(r.name);
      const bool used = std::find(users.begin(), users.end(), family) != users.end();
      for (auto* opt : {r.min_opt, r.max_opt}) {
        if (opt->count() > 0 && !used && std::find(worldgen::kFamilies.begin(), worldgen::kFamilies.end(), family) !=
                                             worldgen::kFamilies.end()) {
          std::string list;
          for (const auto& f : users) list += (list.empty() ? "" : ", ") + f;
          std::cerr << "worldgen: " << opt->get_name() << ": not used by family " << family << " (only by " << list << ")\n";
          return 2;
        }
      }
      worldgen::Range* target = r.name == "width"       ? &p.width_m
                                : r.name == "turn"      ? &p.turn_deg
                                : r.name == "obstacles" ? &p.obstacles
                                : r.name == "radius"    ? &p.radius_m
                                : r.name == "length"    ? &p.length_m
                                                        : &p.clutter;
      if (r.min_opt->count() > 0) target->min = r.min;
      if (r.max_opt->count() > 0) target->max = r.max;
    }

    auto generated = worldgen::generate(p, [&](const std::string& line) {
      if (!quiet) std::cerr << "worldgen: " << line << "\n";
    });
    if (!generated) {
      std::cerr << "worldgen: " << generated.error().message << "\n";
      return generated.error().code == "bad_params" ? 2 : 3;
    }
    if (auto w = worldgen::write_out(out_dir, *generated); !w) {
      std::cerr << "worldgen: " << w.error().message << "\n";
      return 4;
    }
    std::cout << "wrote " << generated->worlds.size() << " " << family << " worlds and manifest.json to " << out_dir << "\n";
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "worldgen: " << e.what() << "\n";
    return 1;
  }
}
