// RouteTrack: arc length, projection windows, loops and start selection on
// hand-made polylines whose numbers are worked out in the comments.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "tools/experiment/route_track.hpp"

namespace experiment {
namespace {

using sim::kPi;  // a using-declaration, not a definition: the files share a unity batch

// An L: (0,0) -> (2,0) -> (2,1): 2 m east then 1 m north, 3 m long.
RouteTrack l_route() { return RouteTrack({{0, 0}, {2, 0}, {2, 1}}, 1); }

// A square loop of side 1 (4 m a lap), counter-clockwise from the origin.
RouteTrack square_loop(int laps) { return RouteTrack({{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0, 0}}, laps); }

TEST(RouteTrack, OpenRouteLengthPointsAndHeadings) {
  const RouteTrack t = l_route();
  EXPECT_FALSE(t.closed());
  EXPECT_EQ(t.laps(), 1);
  EXPECT_DOUBLE_EQ(t.length_m(), 3.0);
  EXPECT_DOUBLE_EQ(t.lap_length_m(), 3.0);
  EXPECT_DOUBLE_EQ(t.point_at(1.5).x, 1.5);   // on the first leg
  EXPECT_DOUBLE_EQ(t.point_at(2.5).y, 0.5);   // 0.5 m up the second leg
  EXPECT_DOUBLE_EQ(t.point_at(99.0).y, 1.0);  // clamped to the end
  EXPECT_NEAR(t.heading_at(1.0), 0.0, 1e-12);
  EXPECT_NEAR(t.heading_at(2.5), kPi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(t.finish_s(0.7), 3.0);     // an open route ends at its end
}

TEST(RouteTrack, ProjectionRespectsTheWindow) {
  const RouteTrack t = l_route();
  // (1.0, 0.3) is 0.3 m above s = 1.0.
  const Projection full = t.project({1.0, 0.3}, 0.0, 3.0);
  EXPECT_NEAR(full.s_m, 1.0, 1e-12);
  EXPECT_NEAR(full.distance_m, 0.3, 1e-12);
  // Restricted to s in [2.2, 3] (the second leg from y = 0.2): the nearest
  // allowed point is (2, 0.3), s = 2.3, 1 m away.
  const Projection late = t.project({1.0, 0.3}, 2.2, 3.0);
  EXPECT_NEAR(late.s_m, 2.3, 1e-12);
  EXPECT_NEAR(late.distance_m, 1.0, 1e-12);
  // Restricted to s in [2.5, 3]: clamped to the window's start (2, 0.5),
  // at distance hypot(1.0, 0.2).
  const Projection later = t.project({1.0, 0.3}, 2.5, 3.0);
  EXPECT_NEAR(later.s_m, 2.5, 1e-12);
  EXPECT_NEAR(later.distance_m, std::hypot(1.0, 0.2), 1e-12);
}

TEST(RouteTrack, LoopIsRepeatedSoAStartAnywhereCoversItsLaps) {
  const RouteTrack t = square_loop(2);
  EXPECT_TRUE(t.closed());
  EXPECT_DOUBLE_EQ(t.lap_length_m(), 4.0);
  EXPECT_DOUBLE_EQ(t.length_m(), 12.0);  // laps + 1 passes
  // Starting at (1, 0.5) heading north: s = 1.5; two laps end at 9.5.
  const double s0 = t.start_s({1.0, 0.5, kPi / 2});
  EXPECT_NEAR(s0, 1.5, 1e-9);
  EXPECT_NEAR(t.finish_s(s0), 9.5, 1e-9);
  EXPECT_NEAR(t.point_at(5.5).x, 1.0, 1e-12);  // one lap later, the same place
  EXPECT_NEAR(t.point_at(5.5).y, 0.5, 1e-12);
}

TEST(RouteTrack, StartAtACrossingPicksTheAlignedPass) {
  // A figure-8-like polyline through the origin twice: first heading
  // north-east (45 deg), later heading north-west (135 deg).
  const RouteTrack t({{0, 0}, {1, 1}, {2, 0}, {1, -1}, {0, 0}, {-1, 1}, {-2, 0}, {-1, -1}, {0, 0}}, 1);
  const double ne = t.start_s({0.0, 0.0, kPi / 4});
  const double nw = t.start_s({0.0, 0.0, 3 * kPi / 4});
  EXPECT_NEAR(ne, 0.0, 1e-9);
  EXPECT_NEAR(nw, 4 * std::sqrt(2.0), 1e-6);  // after the first loop of four legs
}

TEST(RouteTrack, DegenerateRouteIsSafe) {
  const RouteTrack t({}, 1);
  EXPECT_DOUBLE_EQ(t.length_m(), 0.0);
  EXPECT_TRUE(std::isfinite(t.project({1, 1}, 0, 1).distance_m));
}

TEST(RouteTrack, WrapPi) {
  EXPECT_NEAR(wrap_pi(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_pi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_pi(0.25), 0.25, 1e-12);
}

}  // namespace
}  // namespace experiment
