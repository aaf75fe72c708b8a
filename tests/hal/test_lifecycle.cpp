#include <gtest/gtest.h>

#include "hal/fake/fake_robot.hpp"

using hal::FakeRobot;
using hal::State;
using hal::Status;

TEST(RobotLifecycle, FollowsConfigureActivateDeactivate) {
  FakeRobot robot;
  EXPECT_EQ(robot.state(), State::unconfigured);
  EXPECT_FALSE(robot.activate().ok()) << "activate before configure must be refused";
  ASSERT_TRUE(robot.configure().ok());
  EXPECT_EQ(robot.state(), State::inactive);
  ASSERT_TRUE(robot.activate().ok());
  EXPECT_EQ(robot.state(), State::active);
  ASSERT_TRUE(robot.deactivate().ok());
  EXPECT_EQ(robot.state(), State::inactive);
}

TEST(RobotLifecycle, WrongStateErrorNamesTheCallAndState) {
  FakeRobot robot;
  auto r = robot.deactivate();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "wrong_state");
  EXPECT_NE(r.error().message.find("deactivate"), std::string::npos);
  EXPECT_NE(r.error().message.find("unconfigured"), std::string::npos);
}

TEST(RobotLifecycle, FailedConfigureStaysUnconfigured) {
  FakeRobot robot;
  robot.configure_error = common::fail("no_device", "/dev/ttyUSB9: no such device");
  auto r = robot.configure();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "no_device");
  EXPECT_EQ(robot.state(), State::unconfigured);
}

TEST(RobotLifecycle, DeactivateCommandsZero) {
  FakeRobot robot;
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  ASSERT_EQ(robot.write({1.0, 2.0}), Status::ok);
  ASSERT_TRUE(robot.deactivate().ok());
  EXPECT_EQ(robot.last_command().left_rad_s, 0.0);
  EXPECT_EQ(robot.last_command().right_rad_s, 0.0);
}

TEST(FakeRobot, WriteRefusedUnlessActiveAndZeroUnderEstop) {
  FakeRobot robot;
  EXPECT_EQ(robot.write({1.0, 1.0}), Status::error);
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  ASSERT_EQ(robot.emergency_stop(), Status::ok);
  ASSERT_EQ(robot.write({1.0, 1.0}), Status::ok);
  EXPECT_EQ(robot.last_command().left_rad_s, 0.0);
  hal::SensorFrame frame;
  ASSERT_EQ(robot.read(common::Duration{5}, frame), Status::ok);
  EXPECT_TRUE(frame.estop);
  EXPECT_EQ(frame.t, common::Duration{5});
}

// The contract (hal/robot.hpp): a cyclic call returning Status::deactivate
// has deactivated the backend, and activate() (obms's reset) brings it back.
TEST(FakeRobot, StatusDeactivateDeactivatesAndActivateReactivates) {
  FakeRobot robot;
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  ASSERT_EQ(robot.write({1.0, 2.0}), Status::ok);
  robot.inject_status = Status::deactivate;  // e.g. the device was unplugged
  hal::SensorFrame frame;
  EXPECT_EQ(robot.read(common::Duration{1}, frame), Status::deactivate);
  EXPECT_EQ(robot.state(), State::inactive);
  EXPECT_EQ(robot.last_command().left_rad_s, 0.0) << "deactivation commands zero";
  EXPECT_EQ(robot.last_command().right_rad_s, 0.0);
  const std::size_t writes = robot.writes().size();
  EXPECT_EQ(robot.read(common::Duration{2}, frame), Status::deactivate);
  EXPECT_EQ(robot.writes().size(), writes) << "an inactive robot is not deactivated twice";

  robot.inject_status = Status::ok;  // the device is back
  EXPECT_EQ(robot.write({1.0, 1.0}), Status::error) << "inactive until reset";
  ASSERT_TRUE(robot.activate().ok());
  EXPECT_EQ(robot.state(), State::active);
  ASSERT_EQ(robot.write({0.5, 0.5}), Status::ok);
  EXPECT_EQ(robot.last_command().left_rad_s, 0.5);
}

TEST(FakeRobot, StatusDeactivateFromWriteDeactivatesToo) {
  FakeRobot robot;
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  robot.inject_status = Status::deactivate;
  EXPECT_EQ(robot.write({1.0, 1.0}), Status::deactivate);
  EXPECT_EQ(robot.state(), State::inactive);
}

TEST(FakeRobot, StatusErrorLeavesTheRobotActiveForTheOwnerToDecide) {
  FakeRobot robot;
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  robot.inject_status = Status::error;
  hal::SensorFrame frame;
  EXPECT_EQ(robot.read(common::Duration{1}, frame), Status::error);
  EXPECT_EQ(robot.state(), State::active);
}
