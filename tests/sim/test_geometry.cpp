// Sonar cone geometry against distances worked out by hand. Unless a test
// says otherwise the sensor sits at p = (0.25, 0) (the body edge of a robot
// of radius 0.25 m at the origin heading 0), looks along +x, and the beam
// half angle is 15 degrees, so the cone's edge rays point at -15 and +15 deg.

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "sim/geometry.hpp"
#include "sim/simulation.hpp"
#include "sim/world.hpp"

namespace {

using sim::Circle;
using sim::Cone;
using sim::Segment;
using sim::Vec2;

constexpr double kTol = 1e-9;
const double kC15 = std::cos(sim::deg_to_rad(15.0));  // 0.965926
const double kS15 = std::sin(sim::deg_to_rad(15.0));  // 0.258819

Cone beam() { return Cone::make({0.25, 0.0}, 0.0, sim::deg_to_rad(15.0)); }

sim::World world_of(std::vector<Segment> walls, std::vector<Circle> circles = {}) {
  sim::World w;
  w.name = "test";
  w.walls = std::move(walls);
  w.circles = std::move(circles);
  w.starts = {{0.0, 0.0, 0.0}};
  w.route = {{0.0, 0.0}, {1.0, 0.0}};
  w.goal = {{1.0, 0.0}, 0.5};
  return w;
}

TEST(ConeGeometry, WallSquareAheadIsThePerpendicularDistance) {
  // Wall x = 2: the foot of the perpendicular (2, 0) is on the axis.
  // 2 - 0.25 = 1.75.
  EXPECT_NEAR(sim::cone_distance(beam(), Segment{{2, -5}, {2, 5}}), 1.75, kTol);
}

TEST(ConeGeometry, ObliqueWallIsHitByTheNearerEdgeRay) {
  // Wall on the line x + y = 2. Its nearest point to p lies along 45 deg,
  // outside the cone, so the answer is on the +15 deg edge ray:
  // 0.25 + t cos15 + t sin15 = 2  =>  t = 1.75 / (cos15 + sin15) = 1.428869.
  // (The axis ray would give 1.75; the unconstrained perpendicular 1.2374.)
  const double expected = 1.75 / (kC15 + kS15);
  EXPECT_NEAR(expected, 1.4288690166, 1e-9);
  EXPECT_NEAR(sim::cone_distance(beam(), Segment{{4, -2}, {-2, 4}}), expected, kTol);
}

TEST(ConeGeometry, WallParallelToTheAxisIsSeenAtTheEdge) {
  // Side wall y = 0.5 running along the beam: its nearest point (0.25, 0.5)
  // is at 90 deg; the +15 deg edge ray meets y = 0.5 at t = 0.5 / sin15 = 1.931852.
  EXPECT_NEAR(sim::cone_distance(beam(), Segment{{0, 0.5}, {10, 0.5}}), 0.5 / kS15, kTol);
}

TEST(ConeGeometry, SegmentEndpointInsideTheCone) {
  // Short wall x = 2 from y = 0.3 to 1.0: the foot (2, 0) is off the segment,
  // so the nearest point is the end (2, 0.3), at atan(0.3/1.75) = 9.7 deg,
  // inside the cone: sqrt(1.75^2 + 0.3^2) = 1.775528.
  EXPECT_NEAR(sim::cone_distance(beam(), Segment{{2, 0.3}, {2, 1.0}}), std::hypot(1.75, 0.3), kTol);
}

TEST(ConeGeometry, SegmentOutsideTheConeGivesNoEcho) {
  // Wall x = 2 from y = 0.5 up: the +15 deg edge ray crosses x = 2 at
  // y = 1.75 tan15 = 0.4689 < 0.5, so no point of it is in the cone.
  EXPECT_EQ(sim::cone_distance(beam(), Segment{{2, 0.5}, {2, 2.0}}), sim::kNoHit);
  // Behind the sensor.
  EXPECT_EQ(sim::cone_distance(beam(), Segment{{-1, -1}, {-1, 1}}), sim::kNoHit);
}

TEST(ConeGeometry, ConvexCornerPointingAtTheSensor) {
  // Two walls meeting at (3, 0), opening away from the sensor: the corner
  // point itself is nearest, 3 - 0.25 = 2.75.
  const Cone c = beam();
  EXPECT_NEAR(std::min(sim::cone_distance(c, Segment{{3, 0}, {4, 1}}), sim::cone_distance(c, Segment{{3, 0}, {4, -1}})),
              2.75, kTol);
}

TEST(ConeGeometry, ConcaveCornerSeenDiagonally) {
  // Robot at the origin heading 45 deg: sensor at (0.25 cos45, 0.25 sin45) =
  // (0.176777, 0.176777), cone from 30 to 60 deg. Walls x = 2 and y = 2 meet
  // at (2, 2), 2.578 away. Both perpendiculars (0 and 90 deg) are outside the
  // cone; the 30 deg edge meets x = 2 at t = (2 - 0.176777) / cos30 =
  // 2.105277, and by symmetry the 60 deg edge meets y = 2 at the same t.
  const double h = 0.25 / std::sqrt(2.0);
  const Cone c = Cone::make({h, h}, sim::deg_to_rad(45.0), sim::deg_to_rad(15.0));
  const double expected = (2.0 - h) / std::cos(sim::deg_to_rad(30.0));
  EXPECT_NEAR(expected, 2.1052769315, 1e-9);
  EXPECT_NEAR(std::min(sim::cone_distance(c, Segment{{2, -1}, {2, 2}}), sim::cone_distance(c, Segment{{-1, 2}, {2, 2}})),
              expected, kTol);
}

TEST(ConeGeometry, CircleAhead) {
  // Disc at (2, 0) radius 0.5: 2 - 0.25 - 0.5 = 1.25.
  EXPECT_NEAR(sim::cone_distance(beam(), Circle{{2, 0}, 0.5}), 1.25, kTol);
}

TEST(ConeGeometry, CircleOffAxisCaughtByTheEdgeRay) {
  // Disc at (2, 0.8) radius 0.4: its centre is at atan(0.8/1.75) = 24.6 deg,
  // outside the cone, but it reaches into it. Along the +15 deg edge ray u:
  //   w = c - p = (1.75, 0.8); tc = w.u = 1.75 cos15 + 0.8 sin15 = 1.897425
  //   d^2 = |w|^2 - tc^2 = 3.7025 - 3.600223 = 0.102277 (< r^2 = 0.16)
  //   t = tc - sqrt(r^2 - d^2) = 1.897425 - 0.240256 = 1.657169.
  const double tc = 1.75 * kC15 + 0.8 * kS15;
  const double expected = tc - std::sqrt(0.16 - (1.75 * 1.75 + 0.8 * 0.8 - tc * tc));
  EXPECT_NEAR(expected, 1.6571687561, 1e-9);
  EXPECT_NEAR(sim::cone_distance(beam(), Circle{{2, 0.8}, 0.4}), expected, kTol);
}

TEST(ConeGeometry, CircleOutsideTheConeGivesNoEcho) {
  // Centre at 45 deg, radius 0.3 at distance 2.47: it spans 45 +- 7 deg.
  EXPECT_EQ(sim::cone_distance(beam(), Circle{{2, 1.75}, 0.3}), sim::kNoHit);
}

TEST(ConeGeometry, RaysAndPoints) {
  // A segment lying on the ray gives its nearer end.
  EXPECT_NEAR(sim::ray_distance({0, 0}, {1, 0}, Segment{{3, 0}, {5, 0}}), 3.0, kTol);
  EXPECT_EQ(sim::ray_distance({0, 0}, {1, 0}, Segment{{-3, 0}, {-5, 0}}), sim::kNoHit);
  // Ray starting inside a disc.
  EXPECT_EQ(sim::ray_distance({0, 0}, {1, 0}, Circle{{0.1, 0}, 0.5}), 0.0);
  EXPECT_TRUE(sim::in_cone(beam(), {1.0, 0.0}));
  EXPECT_FALSE(sim::in_cone(beam(), {1.0, 1.0}));
  EXPECT_NEAR(sim::wrap_deg(180.0), 180.0, kTol);
  EXPECT_NEAR(sim::wrap_deg(-180.0), 180.0, kTol);
  EXPECT_NEAR(sim::wrap_deg(370.0), 10.0, kTol);
}

TEST(SonarRange, MountingAngleHeadingAndClipping) {
  const sim::SonarSpec ahead{0.0, 15.0, 0.10, 3.00};
  const sim::SonarSpec right{-90.0, 15.0, 0.10, 3.00};
  // Robot at (0, 0) heading 90 deg (+y), wall x = 1: the -90 deg sonar looks
  // along +x from (0.25, 0): 1 - 0.25 = 0.75.
  const auto w = world_of({{{1, -5}, {1, 5}}});
  EXPECT_NEAR(sim::exact_sonar_range(w, {0, 0, sim::deg_to_rad(90)}, 0.25, right), 0.75, kTol);
  // The forward sonar sees nothing within 3 m: reads max.
  EXPECT_EQ(sim::exact_sonar_range(w, {0, 0, sim::deg_to_rad(90)}, 0.25, ahead), 3.00);
  // Wall 5 cm in front of the sensor reads the 0.10 m minimum.
  const auto close = world_of({{{0.30, -1}, {0.30, 1}}});
  EXPECT_EQ(sim::exact_sonar_range(close, {0, 0, 0}, 0.25, ahead), 0.10);
  // Beyond max range (wall 5 m away) reads max.
  const auto far = world_of({{{5.25, -1}, {5.25, 1}}});
  EXPECT_EQ(sim::exact_sonar_range(far, {0, 0, 0}, 0.25, ahead), 3.00);
  // The nearest of several obstacles wins: disc 1.25 m away beats wall 1.75 m.
  const auto both = world_of({{{2, -5}, {2, 5}}}, {{{1.75, 0}, 0.25}});
  EXPECT_NEAR(sim::exact_sonar_range(both, {0, 0, 0}, 0.25, ahead), 1.25, kTol);
}

}  // namespace

namespace {

// Brute force: the nearest of many sample points of the obstacle that lie in
// the cone. For a disc the nearest point of disc-within-cone is always on the
// circle (the apex is outside), so sampling the circle suffices.
template <class PointAt>
double brute(const Cone& c, int samples, PointAt point_at) {
  double best = sim::kNoHit;
  for (int k = 0; k <= samples; ++k) {
    const Vec2 q = point_at(static_cast<double>(k) / samples);
    if (sim::in_cone(c, q)) best = std::min(best, sim::norm(q - c.apex));
  }
  return best;
}

TEST(ConeGeometry, AgreesWithBruteForceOnRandomScenes) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> pos(-3.0, 3.0);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI);
  std::uniform_real_distribution<double> half(sim::deg_to_rad(2.0), sim::deg_to_rad(60.0));
  std::uniform_real_distribution<double> rad(0.05, 1.0);
  constexpr int kSamples = 4000;
  int hits = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Cone c = Cone::make({pos(rng), pos(rng)}, ang(rng), half(rng));
    const Segment s{{pos(rng), pos(rng)}, {pos(rng), pos(rng)}};
    const double exact = sim::cone_distance(c, s);
    const double sampled = brute(c, kSamples, [&](double t) { return s.a + t * (s.b - s.a); });
    const double step = sim::norm(s.b - s.a) / kSamples;  // sampling resolution
    if (sampled != sim::kNoHit) {
      ++hits;
      // The exact answer is never farther than a sampled in-cone point and at
      // most one sample step nearer.
      EXPECT_LE(exact, sampled + 1e-9) << "trial " << trial;
      EXPECT_GE(exact, sampled - step - 1e-9) << "trial " << trial;
    } else if (exact != sim::kNoHit) {
      // No sample fell inside, so only a sliver of the segment shorter than
      // a sample step can be: the exact hit point must lie within one step
      // of a sample that is just outside. Check it is on the cone's edge.
      const Vec2 q = c.apex + exact * sim::unit(std::atan2(c.axis.y, c.axis.x) + c.half_angle_rad);
      const Vec2 r = c.apex + exact * sim::unit(std::atan2(c.axis.y, c.axis.x) - c.half_angle_rad);
      EXPECT_LT(std::min(sim::distance(q, s), sim::distance(r, s)), 1e-6) << "trial " << trial;
    }

    const Circle disc{{pos(rng), pos(rng)}, rad(rng)};
    if (sim::norm(disc.centre - c.apex) <= disc.radius_m) continue;  // apex inside: not a sonar case
    const double exact_c = sim::cone_distance(c, disc);
    const double sampled_c = brute(c, kSamples, [&](double t) {
      return disc.centre + disc.radius_m * sim::unit(2.0 * M_PI * t);
    });
    const double step_c = 2.0 * M_PI * disc.radius_m / kSamples;
    if (sampled_c != sim::kNoHit) {
      ++hits;
      EXPECT_LE(exact_c, sampled_c + 1e-9) << "trial " << trial;
      EXPECT_GE(exact_c, sampled_c - step_c - 1e-9) << "trial " << trial;
    }
  }
  EXPECT_GT(hits, 100);  // the scenes really exercised the cone
}

}  // namespace
