// Odometry over the real TCP server (issue 13): telemetry carries `pose`,
// `odometry_reset` sets it, and on the simulated robot it follows the
// ground truth while the robot drives. Lock-step clock: the run is exact
// and independent of the machine's speed.
#include <cmath>

#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

double heading_gap_deg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

TEST(OdometryE2e, ResetSetsThePoseAndDrivingKeepsItOnTheTruth) {
  RunningDaemon d(testing::sim_lockstep_config(3));
  auto c = d.connect(proto::Role::control, "runner");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  ASSERT_TRUE(cl.step(tick));
  auto t = cl.telemetry_after(tick, 5s);
  ASSERT_TRUE(t);
  tick = t->tick;
  ASSERT_TRUE(t->pose) << "telemetry has no pose";
  ASSERT_TRUE(t->truth);
  // sim_place carried the robot: the estimate did not see it move.
  EXPECT_GT(std::hypot(t->pose->x_m - t->truth->x_m, t->pose->y_m - t->truth->y_m), 0.5);

  // Reset to the true pose, as a user does at a known place.
  auto reset = cl.request("odometry_reset", {{"x", t->truth->x_m}, {"y", t->truth->y_m},
                                             {"heading_deg", t->truth->heading_deg}});
  ASSERT_TRUE(reset) << reset.error().message;
  EXPECT_DOUBLE_EQ((*reset)["x"].get<double>(), t->truth->x_m);
  EXPECT_DOUBLE_EQ((*reset)["y"].get<double>(), t->truth->y_m);

  // Drive up the corridor for 3 s (60 ticks).
  ASSERT_TRUE(cl.set_mode("teleop"));
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(cl.step(tick));
  for (int i = 0; i < 60; ++i) {
    t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "no telemetry after tick " << tick;
    tick = t->tick;
    ASSERT_TRUE(cl.drive(3.0, 3.2));  // a gentle left curve
    ASSERT_TRUE(cl.step(tick));
  }
  t = cl.telemetry_after(tick, 5s);
  ASSERT_TRUE(t && t->pose && t->truth);
  const double moved_m = std::hypot(t->truth->x_m - (*reset)["x"].get<double>(), t->truth->y_m - (*reset)["y"].get<double>());
  EXPECT_GT(moved_m, 0.5) << "the robot did not drive";
  // Exact wheels (the default simulator): only tick quantisation and the
  // compass noise remain, a few millimetres over half a metre.
  EXPECT_LT(std::hypot(t->pose->x_m - t->truth->x_m, t->pose->y_m - t->truth->y_m), 0.02);
  EXPECT_LT(heading_gap_deg(t->pose->heading_deg, t->truth->heading_deg), 1.0);
}

TEST(OdometryE2e, ResetFieldsAreOptionalAndCheckedAndMonitorsMayNotReset) {
  RunningDaemon d(testing::sim_lockstep_config(1));
  auto c = d.connect(proto::Role::control, "runner");
  ASSERT_TRUE(c) << c.error().message;
  auto origin = (*c)->request("odometry_reset");
  ASSERT_TRUE(origin) << origin.error().message;
  EXPECT_EQ((*origin)["x"].get<double>(), 0.0);
  EXPECT_EQ((*origin)["y"].get<double>(), 0.0);
  EXPECT_EQ((*origin)["heading_deg"].get<double>(), 0.0);
  // The heading comes back wrapped to (-180, 180].
  auto wrapped = (*c)->request("odometry_reset", {{"heading_deg", 270.0}});
  ASSERT_TRUE(wrapped);
  EXPECT_NEAR((*wrapped)["heading_deg"].get<double>(), -90.0, 1e-9);
  auto bad = (*c)->request("odometry_reset", {{"x", "north"}});
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, "bad_field");
  EXPECT_NE(bad.error().message.find("x"), std::string::npos);
  auto far = (*c)->request("odometry_reset", {{"y", 2e6}});
  ASSERT_FALSE(far);
  EXPECT_EQ(far.error().code, "bad_field");

  auto m = d.connect(proto::Role::monitor, "viewer");
  ASSERT_TRUE(m) << m.error().message;
  auto refused = (*m)->request("odometry_reset");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, "forbidden");
}

}  // namespace
}  // namespace obms
