#pragma once
// worldgen: draws, checks and writes a family of worlds. generate() does all
// the work in memory; write_out() then puts each file in place atomically
// (temporary file, then rename), so a failed run leaves nothing behind.

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "tools/worldgen/check.hpp"
#include "tools/worldgen/families.hpp"

namespace worldgen {

/// One world, ready to write.
struct GeneratedWorld {
  std::string name;            ///< e.g. "corridor-s17-i3"
  std::string file;            ///< path relative to the output folder, e.g. "train/corridor-s17-i3.json"
  std::string split;           ///< "train", "test", or "all" without --split
  int index = 0;               ///< 0-based index in the family
  int draws = 0;               ///< draws it took to pass the checks
  std::string text;            ///< the file's contents
  nlohmann::ordered_json drawn;  ///< drawn parameters
  CheckReport report;          ///< what the checks measured
};

/// A whole run's output.
struct Generated {
  std::vector<GeneratedWorld> worlds;  ///< in index order
  std::string manifest_text;           ///< manifest.json's contents
  std::vector<std::string> folders;    ///< sub-folders to create even when empty ("train", "test")
};

/// The world's file text in the etc/worlds format: keys in the shipped
/// order, one wall/start/waypoint a line, lengths rounded to mm and headings
/// to 0.01 deg.
[[nodiscard]] std::string world_json_text(const sim::World& world);

/// The name of world `index`: "<family>-s<seed>-i<index>".
[[nodiscard]] std::string world_name(const Params& p, int index);

/// Validates `p`, then draws and checks every world (up to p.attempts draws
/// each). Codes: "bad_params", "no_world" (a world never passed; the message
/// names it and the last reason). `progress` hears one line per world.
[[nodiscard]] common::Result<Generated> generate(const Params& p,
                                                 const std::function<void(const std::string&)>& progress = {});

/// Writes the worlds and manifest.json under `out_dir` (created as needed;
/// code "io" when it cannot be).
[[nodiscard]] common::Result<void> write_out(const std::string& out_dir, const Generated& g);

}  // namespace worldgen
