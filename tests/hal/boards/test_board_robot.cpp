// The composite robot through the hal::Robot interface, over socketpairs to
// the emulator's firmware and to emulated CAN drives: serial MCM + SCM, and a
// mix (CAN motors, SCM sensors, I2C compass and ranger via the SCM's
// pass-through).
#include <gtest/gtest.h>

#include <toml++/toml.h>

#include "hal/boards/board_robot.hpp"
#include "hal/serial/mcm.hpp"
#include "tests/hal/boards/emu_harness.hpp"
#include "tests/hal/can/can_harness.hpp"
#include "tests/support/eventually.hpp"

using namespace std::chrono_literals;
using obms_test::eventually;

namespace {

hal::BoardOpeners serial_openers(test_boards::EmuHarness& emu) {
  hal::BoardOpeners o;
  o.serial = [&emu](const std::string&, const std::string& device, int) { return emu.open(device); };
  return o;
}

const char* kSerialConfig = R"(
[boards.mcm]
kind = "serial_mcm"
device = "emu:mcm"
silence_timeout_ms = 200
[boards.mcm.pid]
kp = 0.8
ki = 3.0
[boards.scm]
kind = "serial_scm"
device = "emu:scm"
)";

}  // namespace

TEST(BoardRobot, SerialBoardsDriveAndSense) {
  test_boards::EmuHarness emu;
  auto robot = hal::make_board_robot(toml::parse(kSerialConfig), hal::RobotDescription{}, serial_openers(emu));
  ASSERT_TRUE(robot) << robot.error().message;
  auto& r = **robot;
  ASSERT_TRUE(r.configure());
  ASSERT_TRUE(r.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{1.5, 1.5});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 1.4 &&
           frame.encoder_ticks[0] > 100;
  }));
  EXPECT_EQ(frame.sonar_count, 7U);
  EXPECT_NEAR(frame.sonar_range_m[3], 2.0, 1e-9);  // the kinematic plant's walls
  EXPECT_TRUE(frame.health.motor_board_ok);
  EXPECT_TRUE(frame.health.sensor_board_ok);
  EXPECT_EQ(frame.health.bad_frames, 0U);
  double kp = 0.0;
  emu.with([&](board_emu::BoardEmulator& e, board_emu::KinematicPlant&) { kp = e.mcm().gains().kp; });
  EXPECT_NEAR(kp, 0.8, 1e-9);  // [boards.mcm.pid] reached the MCM
  ASSERT_TRUE(r.deactivate());
  bool disabled = false;
  ASSERT_TRUE(eventually([&] {
    emu.with([&](board_emu::BoardEmulator& e, board_emu::KinematicPlant&) { disabled = !e.mcm().enabled(); });
    return disabled;
  }));
}

TEST(BoardRobot, EmergencyStopLatchesInTheScmAndHoldsTheWheelsAtZero) {
  test_boards::EmuHarness emu;
  auto robot = hal::make_board_robot(toml::parse(kSerialConfig), hal::RobotDescription{}, serial_openers(emu));
  ASSERT_TRUE(robot);
  auto& r = **robot;
  ASSERT_TRUE(r.configure());
  ASSERT_TRUE(r.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{2.0, 2.0});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 1.9;
  }));
  ASSERT_EQ(r.emergency_stop(), hal::Status::ok);
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{2.0, 2.0});  // ignored while latched
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.estop && frame.wheel_speed_rad_s[0] < 0.05;
  }));
  bool latched = false;
  emu.with([&](board_emu::BoardEmulator& e, board_emu::KinematicPlant&) { latched = e.scm().estop_latched(); });
  EXPECT_TRUE(latched);
  ASSERT_EQ(r.reset_emergency_stop(), hal::Status::ok);
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{1.0, 1.0});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && !frame.estop && frame.wheel_speed_rad_s[0] > 0.9;
  }));
}

TEST(BoardRobot, BumperContactLatchesUntilReleasedAndReset) {
  test_boards::EmuHarness emu;
  auto robot = hal::make_board_robot(toml::parse(kSerialConfig), hal::RobotDescription{}, serial_openers(emu));
  ASSERT_TRUE(robot);
  auto& r = **robot;
  ASSERT_TRUE(r.configure());
  ASSERT_TRUE(r.activate());
  emu.with([](board_emu::BoardEmulator&, board_emu::KinematicPlant& p) { p.bumper_bits = 0x01; });
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{1.0, 1.0});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.estop && frame.bumper_bits == 0x01;
  }));
  (void)r.reset_emergency_stop();  // still pressed: the SCM keeps the latch
  std::this_thread::sleep_for(100ms);
  (void)r.read(common::Duration{0}, frame);
  EXPECT_TRUE(frame.estop);
  emu.with([](board_emu::BoardEmulator&, board_emu::KinematicPlant& p) { p.bumper_bits = 0; });
  std::this_thread::sleep_for(100ms);
  ASSERT_EQ(r.reset_emergency_stop(), hal::Status::ok);
  EXPECT_TRUE(eventually([&] { return r.read(common::Duration{0}, frame) == hal::Status::ok && !frame.estop; }));
}

TEST(BoardRobot, MixedCanMotorsScmSensorsAndI2cViaThePassThrough) {
  test_boards::EmuHarness emu;
  test_can::DriveBus drives;
  hal::RobotDescription d;
  d.extra_sensors = {{"srf08_front", "m"}};
  hal::BoardOpeners o = serial_openers(emu);
  o.can = [&drives](const std::string&, const std::string&) { return drives.open(); };
  const char* config = R"(
[boards.drives]
kind = "can_drives"
interface = "can0"
[boards.scm]
kind = "serial_scm"
device = "emu:scm"
[boards.expansion]
kind = "i2c"
bus = "scm"
[[boards.expansion.devices]]
type = "srf08"
address = 0x70
target = "extra:srf08_front"
[[boards.expansion.devices]]
type = "cmps12"
address = 0x60
target = "compass"
)";
  auto robot = hal::make_board_robot(toml::parse(config), d, o);
  ASSERT_TRUE(robot) << robot.error().message;
  auto& r = **robot;
  auto c = r.configure();
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(r.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] {
    (void)r.write(hal::WheelCommand{1.0, 1.0});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 0.95 &&
           frame.extra[0] > 0.0 && frame.extra[0] < 2.5;
  }));
  // The emulator's SRF08 echoes sonar 3 (2.0 m) through the SCM's I2C bus.
  EXPECT_EQ(frame.extra_count, 1U);
  EXPECT_NEAR(frame.extra[0], 2.0, 0.011);
  EXPECT_EQ(frame.sonar_count, 7U);
  EXPECT_TRUE(frame.health.motor_board_ok);
  EXPECT_TRUE(frame.health.sensor_board_ok);
}

TEST(BoardRobot, ConfigureFailsCleanlyWhenOneBoardIsMissing) {
  test_boards::EmuHarness emu;
  const char* config = R"(
[boards.mcm]
kind = "serial_mcm"
device = "emu:mcm"
[boards.scm]
kind = "serial_scm"
device = "emu:nothing"
)";
  auto robot = hal::make_board_robot(toml::parse(config), hal::RobotDescription{}, serial_openers(emu));
  ASSERT_TRUE(robot);
  auto c = (*robot)->configure();
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, "no_device");
  EXPECT_NE(c.error().message.find("scm (emu:nothing)"), std::string::npos) << c.error().message;
}

TEST(BoardRobot, WriteIsRefusedUnlessActive) {
  test_boards::EmuHarness emu;
  auto robot = hal::make_board_robot(toml::parse(kSerialConfig), hal::RobotDescription{}, serial_openers(emu));
  ASSERT_TRUE(robot);
  EXPECT_EQ((*robot)->write(hal::WheelCommand{1.0, 1.0}), hal::Status::error);
  ASSERT_TRUE((*robot)->configure());
  EXPECT_EQ((*robot)->write(hal::WheelCommand{1.0, 1.0}), hal::Status::error);
}

TEST(BoardRobot, SonarCountOtherThanTheDescriptionIsASensorFault) {
  test_boards::EmuHarness emu;  // its SCM reports 7 sonars
  hal::RobotDescription d;
  d.sonars.resize(5);
  auto robot = hal::make_board_robot(toml::parse(kSerialConfig), d, serial_openers(emu));
  ASSERT_TRUE(robot);
  auto& r = **robot;
  ASSERT_TRUE(r.configure());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] { return r.read(common::Duration{0}, frame) == hal::Status::error; }));
  EXPECT_FALSE(frame.health.sensor_board_ok);
  EXPECT_TRUE(frame.health.motor_board_ok);
}
