// CAN frame set, the drive emulator's firmware logic on explicit time, and
// the CanDrives part over a socketpair carrying struct can_frame.
#include <gtest/gtest.h>

#include <vector>

#include "hal/can/can_drives.hpp"
#include "hal/can/drive_emulator.hpp"
#include "hal/can/protocol.hpp"
#include "tests/hal/can/can_harness.hpp"
#include "tests/support/eventually.hpp"

using namespace hal::can;
using namespace std::chrono_literals;

TEST(CanProtocol, SetpointIsMicroRadPerSecondOnTheNodesId) {
  const can_frame f = make_setpoint(3, -1.5);
  EXPECT_EQ(f.can_id, 0x203U);
  EXPECT_EQ(f.can_dlc, 4);
  // -1500000 = 0xFFE91CA0, little-endian.
  EXPECT_EQ(f.data[0], 0xA0);
  EXPECT_EQ(f.data[1], 0x1C);
  EXPECT_EQ(f.data[2], 0xE9);
  EXPECT_EQ(f.data[3], 0xFF);
  EXPECT_NEAR(*parse_setpoint(f, 3), -1.5, 1e-9);
  EXPECT_FALSE(parse_setpoint(f, 4));
}

TEST(CanProtocol, FeedbackRoundTripsAndRejectsBadFrames) {
  Feedback fb{2, -123456, 3.25, NodeState::operational, kFaultWatchdog};
  can_frame f = make_feedback(fb);
  EXPECT_EQ(f.can_id, 0x182U);
  auto got = parse_feedback(f);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->ticks, -123456);
  EXPECT_NEAR(got->speed_rad_s, 3.25, 1e-9);
  EXPECT_EQ(got->state, NodeState::operational);
  can_frame short_frame = f;
  short_frame.can_dlc = 7;
  EXPECT_FALSE(parse_feedback(short_frame));
  can_frame rtr = f;
  rtr.can_id |= CAN_RTR_FLAG;
  EXPECT_FALSE(parse_feedback(rtr));
  can_frame bad_state = f;
  bad_state.data[6] = 0x33;
  EXPECT_FALSE(parse_feedback(bad_state));
}

TEST(CanProtocol, NmtAddressesOneNodeOrAll) {
  EXPECT_EQ(parse_nmt(make_nmt(NmtCommand::start, 0), 5), NmtCommand::start);
  EXPECT_EQ(parse_nmt(make_nmt(NmtCommand::stop, 5), 5), NmtCommand::stop);
  EXPECT_FALSE(parse_nmt(make_nmt(NmtCommand::stop, 6), 5));
}

TEST(CanSocket, OpeningWithoutKernelSupportOrInterfaceIsAClearError) {
  // This machine's kernel has no CAN; a machine with CAN but no "obmsnocan0"
  // interface must still fail clearly.
  auto s = CanSocket::open("obmsnocan0");
  ASSERT_FALSE(s);
  EXPECT_TRUE(s.error().code == "no_can_support" || s.error().code == "no_device") << s.error().code;
  EXPECT_NE(s.error().message.find("obmsnocan0"), std::string::npos);
}

TEST(CanSocket, OverlongInterfaceNameIsRefused) {
  auto s = CanSocket::open("a_very_long_interface_name");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, "bad_config");
}

TEST(DriveEmulator, MovesOnlyWhenOperationalAndStopsOnTheWatchdog) {
  std::vector<can_frame> out;
  DriveEmulator drive(1, 100.0, [&](const can_frame& f) { out.push_back(f); });
  drive.step(0ms);
  drive.on_frame(make_setpoint(1, 2.0), 1ms);
  drive.step(100ms);
  EXPECT_EQ(drive.speed_rad_s(), 0.0);  // pre-operational ignores setpoints
  drive.on_frame(make_nmt(NmtCommand::start, 0), 100ms);
  for (int ms = 110; ms <= 300; ms += 10) {
    drive.on_frame(make_setpoint(1, 2.0), std::chrono::milliseconds(ms));
    drive.step(std::chrono::milliseconds(ms));
  }
  EXPECT_NEAR(drive.speed_rad_s(), 2.0, 0.05);  // 190 ms = ~4 time constants
  drive.step(500ms);  // 200 ms since the last setpoint: not yet (> 200 trips)
  EXPECT_EQ(drive.fault_bits() & kFaultWatchdog, 0);
  drive.step(501ms);
  EXPECT_NE(drive.fault_bits() & kFaultWatchdog, 0);
  EXPECT_EQ(drive.setpoint_rad_s(), 0.0);
  bool emcy = false;
  for (const auto& f : out) emcy = emcy || parse_emergency(f).has_value();
  EXPECT_TRUE(emcy);
}

TEST(DrivePairState, UnwrapsTicksAndNeedsBothDrivesFresh) {
  DrivePairState s(1, 2);
  s.on_frame(make_feedback(Feedback{1, 2147483640, 0.0, NodeState::operational, 0}), 0ms);
  s.on_frame(make_feedback(Feedback{1, -2147483640, 0.0, NodeState::operational, 0}), 10ms);
  EXPECT_EQ(s.ticks[0], 16);
  EXPECT_FALSE(s.fresh(10ms, 300ms));  // the right drive never spoke
  s.on_frame(make_feedback(Feedback{2, 0, 0.0, NodeState::operational, 0}), 10ms);
  EXPECT_TRUE(s.fresh(10ms, 300ms));
  EXPECT_FALSE(s.fresh(311ms, 300ms));
}

TEST(CanDrives, ConfigureActivateDriveAndDeactivateOverASocketpair) {
  test_can::DriveBus bus;
  CanDrivesConfig c;
  c.interface = "socketpair";
  CanDrives drives(c, [&] { return bus.open(); });
  auto r = drives.configure();
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(drives.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(obms_test::eventually([&] {
    (void)drives.write(hal::WheelCommand{1.0, -1.0});
    return drives.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 0.95;
  }));
  EXPECT_LT(frame.wheel_speed_rad_s[1], -0.95);
  EXPECT_TRUE(obms_test::eventually([&] {
    (void)drives.write(hal::WheelCommand{1.0, -1.0});
    (void)drives.read(common::Duration{0}, frame);
    return frame.encoder_ticks[0] > 100 && frame.encoder_ticks[1] < -100;
  }));
  ASSERT_TRUE(drives.deactivate());
  bool stopped = false;
  ASSERT_TRUE(obms_test::eventually([&] {
    bus.with([&](DriveEmulator& l, DriveEmulator& rr) {
      stopped = l.state() == NodeState::stopped && rr.state() == NodeState::stopped;
    });
    return stopped;
  }));
}

TEST(CanDrives, WrongProtocolVersionIsAClearConfigureError) {
  test_can::DriveBus bus(9);
  CanDrives drives(CanDrivesConfig{}, [&] { return bus.open(); });
  auto r = drives.configure();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "protocol_version");
  EXPECT_NE(r.error().message.find("version 9"), std::string::npos);
}

TEST(CanDrives, MissingDriveIsAClearConfigureError) {
  test_can::DriveBus bus;
  CanDrivesConfig c;
  c.right_node = 7;  // nobody answers as node 7
  c.version_timeout = 200ms;
  CanDrives drives(c, [&] { return bus.open(); });
  auto r = drives.configure();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_reply");
  EXPECT_NE(r.error().message.find("node 7"), std::string::npos);
}

TEST(CanDrives, SilentDriveIsAFaultAndItsWatchdogStopsIt) {
  test_can::DriveBus bus;
  CanDrivesConfig c;
  c.silence_timeout = 150ms;
  CanDrives drives(c, [&] { return bus.open(); });
  ASSERT_TRUE(drives.configure());
  ASSERT_TRUE(drives.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(obms_test::eventually([&] {
    (void)drives.write(hal::WheelCommand{2.0, 2.0});
    return drives.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 1.9;
  }));
  // The left drive stops hearing and answering (a cut cable to it).
  bus.with([](DriveEmulator& l, DriveEmulator&) { l.set_silent(true); });
  EXPECT_TRUE(obms_test::eventually([&] {
    (void)drives.write(hal::WheelCommand{2.0, 2.0});
    return drives.read(common::Duration{0}, frame) == hal::Status::error;
  }));
  EXPECT_FALSE(drives.health().ok);
  // Without setpoints reaching it, the drive's own watchdog zeroes it.
  bool tripped = false;
  EXPECT_TRUE(obms_test::eventually([&] {
    bus.with([&](DriveEmulator& l, DriveEmulator&) { tripped = (l.fault_bits() & kFaultWatchdog) != 0; });
    return tripped;
  }));
}
