#pragma once
// The world families: what each one draws, its parameter ranges and the
// checks that refuse impossible parameters before anything is drawn.
// etc/worlds/README.md ("Generated families") documents them.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "sim/world.hpp"
#include "tools/worldgen/rng.hpp"

namespace worldgen {

/// The families, in the order they are listed in messages.
/// "slalom" (issue 28) is the obstacles family with 2-3 obstacles passed
/// on alternating sides: the same view (an obstacle ahead, met from the
/// side the last one was passed on) needs the other turn each time.
inline const std::vector<std::string> kFamilies = {"corridor", "sbend", "obstacles", "room", "slalom"};

/// Design constants shared by every family (etc/worlds/README.md, "Design
/// of the shipped worlds").
inline constexpr double kBodyRadiusM = 0.25;      ///< [m] the robot is a disc of this radius
inline constexpr double kMinTurnRadiusM = 0.8;    ///< [m] no route arc, and no turn the follower drives on it, is tighter
/// [m] the tightest arc the families draw: pure pursuit (lookahead 0.6 m)
/// starts a turn early, ends up a little inside the arc and then turns
/// 6 - 7 % tighter than the arc to catch up, so arcs of 0.9 m are driven at
/// 0.8 m or more.
inline constexpr double kDrawTurnRadiusM = 0.9;
inline constexpr double kDesignMarginM = 0.05;    ///< [m] drawn on top of the clearance round obstacles
inline constexpr double kGoalRadiusM = 0.5;       ///< [m] goal circle
inline constexpr double kStartLateralM = 0.2;     ///< [m] starts 1 and 2 sit this far either side of the route
inline constexpr double kStartTurnDeg = 10.0;     ///< [deg] starts 3 and 4 are turned by this much

/// An inclusive range of a drawn parameter.
struct Range {
  double min = 0.0;  ///< inclusive
  double max = 0.0;  ///< inclusive
};

/// Everything the command line sets. Ranges a family does not use are ignored.
struct Params {
  std::string family;           ///< one of kFamilies
  std::uint64_t seed = 1;       ///< user seed
  int count = 8;                ///< worlds to write, >= 1
  std::optional<double> split;  ///< fraction of worlds in train/ (the rest in test/), in [0, 1]
  double clearance_m = 0.4;     ///< [m] between the robot's edge and any obstacle, along the route
  int attempts = 100;           ///< draws per world before giving up
  double rotate_deg = 0.0;      ///< [deg] every world turned by this about the origin, CCW (same draws)
  Range width_m{1.3, 2.0};      ///< [m] corridor width (corridor, sbend)
  Range turn_deg{45, 135};      ///< [deg] turn angle (corridor, sbend, room)
  Range obstacles{1, 3};        ///< number of obstacles (obstacles)
  Range radius_m{0.3, 0.5};     ///< [m] obstacle radius (obstacles, room)
  Range length_m{7.5, 13.0};    ///< [m] room length (obstacles, room)
  Range clutter{2, 4};          ///< number of clutter items (room)
};

/// The parameters with `family`'s defaults (an unknown family keeps the corridor's).
[[nodiscard]] Params defaults_for(const std::string& family);

/// Which families use a flag ("--width-min" -> {"corridor", "sbend"}); empty for common flags.
[[nodiscard]] std::vector<std::string> families_using(const std::string& flag);

/// Refuses impossible parameters; the message names the flag and says why
/// (code "bad_params").
[[nodiscard]] common::Result<void> validate(const Params& p);

/// One drawn world before it is checked.
struct Candidate {
  sim::World world;             ///< headings in radians, as sim::parse_world returns them
  nlohmann::ordered_json drawn; ///< the drawn parameters, for the manifest
};

/// Draws one candidate world of p.family named `name`. Fails (code "draw")
/// with the reason when this draw cannot be built (the caller redraws).
[[nodiscard]] common::Result<Candidate> draw(const Params& p, const std::string& name, Rng& rng);

/// The shortest room (best case: smallest obstacles, offsets helping) that
/// takes `n` obstacles of radius `radius_m` with the given clearance [m].
[[nodiscard]] double min_room_length(int n, double radius_m, double clearance_m);

}  // namespace worldgen
