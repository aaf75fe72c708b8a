#pragma once
// The checks every generated world passes before it is written: it parses
// with sim::parse_world from the very text that goes into the file, keeps
// the design rules of etc/worlds/README.md (clearance along the route, turn
// radii, starts on the route, the goal at its end, no crossing walls), and
// sim::RouteFollower, with sensor noise on, completes it from every start
// without touching anything, and from starts[0] (on the route, along it)
// never turns tighter than the design rule allows.

#include <cstdint>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "sim/route.hpp"
#include "tools/worldgen/families.hpp"

namespace worldgen {

/// What the checks demand.
struct CheckOptions {
  double body_radius_m = kBodyRadiusM;        ///< [m] robot radius
  double clearance_m = 0.4;                   ///< [m] robot edge to any obstacle, everywhere along the route
  double tolerance_m = 0.005;                 ///< [m] slack for the file's mm rounding and polygonised arcs
  double min_turn_radius_m = kMinTurnRadiusM; ///< [m] tightest route arc, and tightest turn driven from starts[0]
  double min_driven_clearance_m = 0.2;        ///< [m] robot edge to any obstacle while the follower drives (as tests/sim/test_route.cpp)
  double max_run_s = 120.0;                   ///< [s] simulated time allowed per run
  std::uint64_t seed = 1;                     ///< noise seed of the run from start i is seed + i
  sim::FollowerOptions follower;              ///< the pure-pursuit operator (defaults as sim-drive)
};

/// One run of the follower from a start.
struct StartRun {
  double time_s = 0.0;                 ///< [s] until the run was complete
  double min_clearance_m = 0.0;        ///< [m] least robot edge to obstacle distance
  double max_deviation_m = 0.0;        ///< [m] farthest the robot centre strayed from the route once 1.5 m in
  double tightest_turn_m = 0.0;        ///< [m] smallest driven turn radius (v / w) at more than 0.1 m/s
};

/// What the checks measured.
struct CheckReport {
  double route_clearance_m = 0.0;      ///< [m] least robot edge to obstacle distance along the route
  double route_turn_radius_m = 0.0;    ///< [m] tightest turn of the route's waypoints
  std::vector<StartRun> runs;          ///< one per start
};

/// Parses `text` (naming it `source` in messages) and runs every check.
/// Fails (code "bad_world" from the parser, "check" otherwise) with the
/// first rule broken.
[[nodiscard]] common::Result<CheckReport> check_world_text(const std::string& text, const std::string& source,
                                                           const CheckOptions& options);

}  // namespace worldgen
