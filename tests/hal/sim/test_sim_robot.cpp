// hal::SimRobot: the lifecycle contract of hal/robot.hpp on the simulator,
// the frame it fills, and hal::SimControl.

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "hal/sim/sim_robot.hpp"

namespace {

const std::string kWorlds = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/";

sim::World corridor() {
  auto w = sim::load_world(kWorlds + "corridor.json");
  EXPECT_TRUE(w.ok()) << w.error().message;
  return std::move(w).value();
}

sim::SimOptions exact() {
  sim::SimOptions o;
  o.noise_scale = 0.0;
  return o;
}

common::Duration at_s(double s) { return common::from_seconds(s); }

TEST(SimRobot, LifecycleGatesTheCyclicCalls) {
  hal::SimRobot robot(corridor(), hal::RobotDescription{}, exact(), 1);
  hal::SensorFrame frame;
  EXPECT_EQ(robot.state(), hal::State::unconfigured);
  EXPECT_EQ(robot.read(at_s(0), frame), hal::Status::error);
  EXPECT_EQ(robot.write({1, 1}), hal::Status::error);
  EXPECT_FALSE(robot.place({0.8, 1.0, 0}).ok());

  ASSERT_TRUE(robot.configure().ok());
  EXPECT_EQ(robot.read(at_s(0.05), frame), hal::Status::ok);  // sensors work while inactive
  EXPECT_EQ(robot.write({1, 1}), hal::Status::error);          // motors do not

  ASSERT_TRUE(robot.activate().ok());
  EXPECT_EQ(robot.write({5, 5}), hal::Status::ok);
  ASSERT_EQ(robot.read(at_s(2.0), frame), hal::Status::ok);
  ASSERT_TRUE(frame.truth.has_value());
  const double y_moving = frame.truth->y_m;
  EXPECT_GT(y_moving, 0.6 + 0.4);  // start 0 is (0.8, 0.6) heading +y
  EXPECT_GT(frame.wheel_speed_rad_s[0], 4.0);

  ASSERT_TRUE(robot.deactivate().ok());  // zero setpoints, power off: it brakes
  ASSERT_EQ(robot.read(at_s(4.0), frame), hal::Status::ok);
  EXPECT_NEAR(frame.wheel_speed_rad_s[0], 0.0, 0.2);
  EXPECT_EQ(robot.write({5, 5}), hal::Status::error);
}

TEST(SimRobot, FrameCarriesEverySensor) {
  hal::RobotDescription d;
  d.extra_sensors = {{"srf08_rear", "m"}};
  hal::SimRobot robot(corridor(), d, exact(), 1);
  ASSERT_TRUE(robot.configure().ok());
  hal::SensorFrame f;
  ASSERT_EQ(robot.read(at_s(0.1), f), hal::Status::ok);
  EXPECT_EQ(f.t, at_s(0.1));
  EXPECT_EQ(f.sonar_count, 7u);
  // Start (0.8, 0.6) heading 90 deg in a corridor 1.6 m wide: the -90 deg
  // sonar looks at the wall x = 1.6 from x = 0.8 + 0.25: 0.55 m.
  EXPECT_NEAR(f.sonar_range_m[0], 0.55, 1e-9);
  EXPECT_NEAR(f.sonar_range_m[6], 0.55, 1e-9);
  EXPECT_NEAR(f.compass_heading_deg, 90.0, 1e-9);
  EXPECT_EQ(f.bumper_bits, 0);
  EXPECT_FALSE(f.estop);
  EXPECT_TRUE(f.health.motor_board_ok);
  EXPECT_EQ(f.extra_count, 1u);
  EXPECT_TRUE(std::isnan(f.extra[0]));  // expansion sensors are not simulated
  EXPECT_EQ(robot.world_name(), "corridor");
}

TEST(SimRobot, EmergencyStopLatchesUntilReset) {
  hal::SimRobot robot(corridor(), hal::RobotDescription{}, exact(), 1);
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  hal::SensorFrame f;
  ASSERT_EQ(robot.write({5, 5}), hal::Status::ok);
  ASSERT_EQ(robot.read(at_s(1.0), f), hal::Status::ok);
  ASSERT_EQ(robot.emergency_stop(), hal::Status::ok);
  ASSERT_EQ(robot.write({5, 5}), hal::Status::ok);  // accepted, but the power is cut
  ASSERT_EQ(robot.read(at_s(3.0), f), hal::Status::ok);
  EXPECT_TRUE(f.estop);
  EXPECT_NEAR(f.wheel_speed_rad_s[0], 0.0, 0.2);
  const double y_stopped = f.truth->y_m;
  ASSERT_EQ(robot.reset_emergency_stop(), hal::Status::ok);
  ASSERT_EQ(robot.read(at_s(4.0), f), hal::Status::ok);
  EXPECT_FALSE(f.estop);
  EXPECT_NEAR(f.truth->y_m, y_stopped, 1e-3);  // setpoints stayed zero
}

TEST(SimRobot, BumpingAWallTripsTheEstopInTheFrame) {
  hal::SimRobot robot(corridor(), hal::RobotDescription{}, exact(), 1);
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  // Face the right wall (x = 1.6) from the corridor centre and drive.
  ASSERT_TRUE(robot.place({0.8, 1.5, 0.0}).ok());
  hal::SensorFrame f;
  ASSERT_EQ(robot.write({5, 5}), hal::Status::ok);
  ASSERT_EQ(robot.read(at_s(5.0), f), hal::Status::ok);
  EXPECT_TRUE(f.estop);
  EXPECT_EQ(f.bumper_bits & 0x01, 0x01);
  EXPECT_NEAR(f.truth->x_m, 1.6 - 0.25, 1e-4);
}

TEST(SimControl, PlaceMovesTheRobotAndRejectsOverlap) {
  hal::SimRobot robot(corridor(), hal::RobotDescription{}, exact(), 1);
  ASSERT_TRUE(robot.configure().ok());
  hal::SimControl& control = robot;
  ASSERT_TRUE(control.place({0.8, 2.0, 0.0}).ok());
  hal::SensorFrame f;
  ASSERT_EQ(robot.read(at_s(0.1), f), hal::Status::ok);
  EXPECT_NEAR(f.truth->x_m, 0.8, 1e-12);
  EXPECT_NEAR(f.truth->y_m, 2.0, 1e-12);
  EXPECT_NEAR(f.compass_heading_deg, 0.0, 1e-9);
  // Heading 0 at (0.8, 2.0): the forward sonar looks at x = 1.6 from 1.05.
  EXPECT_NEAR(f.sonar_range_m[3], 0.55, 1e-9);
  auto bad = control.place({1.5, 2.0, 0.0});  // 0.1 m from the wall
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "collision");
}

TEST(SimControl, ReseedAndNoiseScale) {
  auto reading = [](std::uint64_t seed, double scale) {
    hal::SimRobot robot(corridor(), hal::RobotDescription{}, sim::SimOptions{}, 99);
    EXPECT_TRUE(robot.configure().ok());
    robot.set_noise_scale(scale);
    robot.reseed(seed);
    EXPECT_TRUE(robot.place({0.8, 2.0, sim::deg_to_rad(90)}).ok());
    hal::SensorFrame f;
    EXPECT_EQ(robot.read(at_s(0.5), f), hal::Status::ok);
    return f.sonar_range_m;
  };
  EXPECT_EQ(reading(5, 1.0), reading(5, 1.0));
  EXPECT_NE(reading(5, 1.0), reading(6, 1.0));
  const auto exact_reading = reading(5, 0.0);
  EXPECT_NEAR(exact_reading[0], 0.55, 1e-12);
}

TEST(SimRobot, ConfigureErrorsNameTheField) {
  hal::RobotDescription d;
  d.wheel_radius_m = -0.08;
  hal::SimRobot bad_body(corridor(), d, exact(), 1);
  auto r = bad_body.configure();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("robot.wheel_radius_m:", 0), 0u) << r.error().message;
  EXPECT_EQ(bad_body.state(), hal::State::unconfigured);

  hal::SimRobot bad_start(corridor(), hal::RobotDescription{}, exact(), 1, 42);
  auto s = bad_start.configure();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("sim.start"), std::string::npos);

  hal::SimRobot other_start(corridor(), hal::RobotDescription{}, exact(), 1, 1);
  ASSERT_TRUE(other_start.configure().ok());
  hal::SensorFrame f;
  ASSERT_EQ(other_start.read(at_s(0), f), hal::Status::ok);
  EXPECT_NEAR(f.truth->x_m, 0.55, 1e-12);  // starts[1] = (0.55, 0.8, 90)
}

// Issue 30: the frame carries the simulator's battery; place() does not
// charge it (the robot was carried), reseed() does (same seed, same readings).
TEST(SimRobot, FrameCarriesTheBatteryAndReseedChargesIt) {
  hal::SimRobot robot(corridor(), hal::RobotDescription{}, exact(), 1);
  ASSERT_TRUE(robot.configure().ok());
  ASSERT_TRUE(robot.activate().ok());
  hal::SensorFrame frame;
  ASSERT_EQ(robot.read(at_s(0.05), frame), hal::Status::ok);
  ASSERT_TRUE(frame.battery.present);
  // A full 8S LiFePO4 pack (27.6 V at rest) under 40 W: 1.45 A through 0.08 Ohm sags 0.12 V.
  EXPECT_NEAR(frame.battery.voltage_v, 27.484, 0.005);
  EXPECT_NEAR(frame.battery.current_a, 40.0 / frame.battery.voltage_v, 0.01);
  ASSERT_TRUE(frame.battery.temperature_c);
  ASSERT_EQ(robot.read(at_s(60.0), frame), hal::Status::ok);
  const double after_a_minute = frame.battery.charge_fraction;
  // 40 W for a minute from 2.5 A h at about 27 V: about 0.6 % of the charge.
  EXPECT_NEAR(1.0 - after_a_minute, 40.0 * 60.0 / 27.3 / (2.5 * 3600.0), 0.001);
  ASSERT_TRUE(robot.place({0.8, 1.0, 1.5707963}).ok());
  ASSERT_EQ(robot.read(at_s(60.05), frame), hal::Status::ok);
  EXPECT_LT(frame.battery.charge_fraction, after_a_minute + 1e-9);
  robot.reseed(1);
  ASSERT_EQ(robot.read(at_s(60.1), frame), hal::Status::ok);
  EXPECT_GT(frame.battery.charge_fraction, 0.9999);
}

}  // namespace
