// Odometry with compass fusion near steel (issue 34): the simulated robot
// drives the figure-8 route through the HAL with obms's estimator
// (obms/control/odometry.hpp). Outside every magnetic disturbance zone the
// fused estimate stays within its documented error (docs/results/
// odometry.md: at most 2 % of the distance); with a zone on the route the
// compass misleads it there, the error grows, and it recovers its heading
// once the robot has left the zone instead of running away.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "common/clock.hpp"
#include "hal/sim/sim_robot.hpp"
#include "obms/control/odometry.hpp"
#include "sim/route.hpp"
#include "sim/world.hpp"

namespace {

struct Drift {
  double distance_m = 0.0;
  double final_m = 0.0;          // fused position error at the end
  double worst_m = 0.0;          // ... and its largest along the way
  double final_heading_deg = 0.0;
  double worst_heading_deg = 0.0;
};

Drift drive(sim::World world) {
  Drift out;
  const hal::RobotDescription description;
  sim::SimOptions options;  // noise on (compass 1 deg)
  options.wheel_error = {0.002, -0.002, 0.01};  // bench-odometry's plain uncalibrated robot
  hal::SimRobot robot(world, description, options, 1, 0);
  EXPECT_TRUE(robot.configure().ok());
  EXPECT_TRUE(robot.activate().ok());
  obms::Odometry odo(description, obms::OdometryOptions{});
  const sim::Pose start = world.starts[0];
  odo.reset({start.x_m, start.y_m, start.heading_rad});
  sim::RouteFollower follower(world);
  follower.reset(start);
  common::SimClock clock;
  hal::SensorFrame frame;
  hal::Pose2D last{start.x_m, start.y_m, start.heading_rad};
  for (int tick = 0; tick < 20 * 120 && !follower.finished(); ++tick) {
    EXPECT_EQ(robot.read(clock.now(), frame), hal::Status::ok);
    const hal::Pose2D truth = *frame.truth;
    out.distance_m += std::hypot(truth.x_m - last.x_m, truth.y_m - last.y_m);
    last = truth;
    odo.update(frame);
    const auto& p = odo.pose();
    const double e = std::hypot(p.x_m - truth.x_m, p.y_m - truth.y_m);
    const double h = std::abs(std::remainder(p.heading_rad - truth.heading_rad, 2.0 * M_PI)) * 180.0 / M_PI;
    out.final_m = e;
    out.worst_m = std::max(out.worst_m, e);
    out.final_heading_deg = h;
    out.worst_heading_deg = std::max(out.worst_heading_deg, h);
    const auto w = sim::wheel_speeds(follower.update({truth.x_m, truth.y_m, truth.heading_rad}), description.wheel_radius_m,
                                     description.wheel_base_m);
    EXPECT_EQ(robot.write({w[0], w[1]}), hal::Status::ok);
    clock.advance(common::from_seconds(0.05));
  }
  EXPECT_TRUE(follower.finished());
  if (std::getenv("OBMS_PRINT_DRIFT") != nullptr)
    std::printf("distance %.2f m, final %.3f m, worst %.3f m, heading final %.2f worst %.2f deg\n", out.distance_m, out.final_m,
                out.worst_m, out.final_heading_deg, out.worst_heading_deg);
  return out;
}

sim::World figure8() {
  auto w = sim::load_world(std::string(OBMS_SOURCE_DIR) + "/etc/worlds/figure8.json");
  EXPECT_TRUE(w.ok());
  return *w;
}

TEST(CompassZones, OutsideTheZonesTheFusedOdometryKeepsItsDocumentedError) {
  sim::World w = figure8();
  // Steel in the corners of the room, more than 1.5 m (three radii) from the route.
  w.magnetic_zones = {{{0.2, 0.2}, 30.0, 0.5}, {{8.8, 4.8}, -30.0, 0.5}};
  const Drift d = drive(w);
  EXPECT_GT(d.distance_m, 14.0);
  EXPECT_LE(d.final_m, 0.02 * d.distance_m);
  EXPECT_LE(d.worst_m, 0.02 * d.distance_m);
}

TEST(CompassZones, InsideAZoneTheEstimateDegradesAndRecovers) {
  const Drift clean = drive(figure8());
  sim::World w = figure8();
  // A 25 deg disturbance on the far side of the right loop (6.5 + 1.1, 2.5),
  // half of it 0.6 m away.
  w.magnetic_zones = {{{7.6, 2.5}, 25.0, 0.6}};
  const Drift d = drive(w);
  // The compass misled the estimate there: its heading was off by a good
  // part of the offset, and the position error grew beyond the clean run's.
  EXPECT_GT(d.worst_heading_deg, 8.0);
  EXPECT_GT(d.worst_m, clean.worst_m + 0.05);
  // Gracefully: the filter follows the compass only with its 2 s time
  // constant, so the heading never takes the whole offset, and after the
  // zone the compass pulls it back (the end of the route is 1 m or more away).
  EXPECT_LT(d.worst_heading_deg, 25.0);
  EXPECT_LT(d.final_heading_deg, 3.0);
  EXPECT_LE(d.final_m, 0.05 * d.distance_m);
}

}  // namespace
