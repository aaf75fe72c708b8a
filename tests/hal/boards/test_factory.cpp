// make_board_robot: config errors name the table and key; device errors at
// configure() name the board and device.
#include <gtest/gtest.h>

#include <toml++/toml.h>

#include "hal/boards/board_robot.hpp"

namespace {

common::Result<std::unique_ptr<hal::Robot>> build(const char* text, hal::RobotDescription d = {}) {
  const toml::table t = toml::parse(text);
  return hal::make_board_robot(t, d);
}

void expect_bad(const char* text, const std::string& code, const std::string& needle) {
  auto r = build(text);
  ASSERT_FALSE(r) << text;
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_NE(r.error().message.find(needle), std::string::npos) << r.error().message;
}

}  // namespace

TEST(BoardConfig, MissingBoardsTable) { expect_bad("[robot]\nmass_kg = 40\n", "bad_config", "[boards]"); }

TEST(BoardConfig, UnknownKindNamesTheTable) {
  expect_bad("[boards.mcm]\nkind = \"usb_magic\"\ndevice = \"/dev/x\"\n", "bad_config", "boards.mcm.kind: 'usb_magic' is unknown");
}

TEST(BoardConfig, MissingDeviceKey) {
  expect_bad("[boards.mcm]\nkind = \"serial_mcm\"\n", "bad_config", "[boards.mcm] missing required key 'device'");
}

TEST(BoardConfig, UnsupportedBaud) {
  expect_bad("[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\nbaud = 12345\n", "bad_config", "boards.mcm.baud: 12345 is not supported");
}

TEST(BoardConfig, NoWheelBoard) {
  expect_bad("[boards.scm]\nkind = \"serial_scm\"\ndevice = \"/dev/ttyUSB1\"\n", "bad_config", "no board drives the wheels");
}

TEST(BoardConfig, TwoWheelBoards) {
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.drives]\nkind = \"can_drives\"\ninterface = \"can0\"\n",
      "bad_config", "more than one board drives the wheels");
}

TEST(BoardConfig, SameCanNodeTwice) {
  expect_bad("[boards.drives]\nkind = \"can_drives\"\ninterface = \"can0\"\nleft_node = 3\nright_node = 3\n", "bad_config",
             "must differ");
}

TEST(BoardConfig, I2cOnScmWithoutAnScm) {
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.ext]\nkind = \"i2c\"\nbus = \"scm\"\n[[boards.ext.devices]]\ntype = \"cmps12\"\n",
      "bad_config", "needs a [boards.*] table with kind = serial_scm");
}

TEST(BoardConfig, I2cTargetMustExist) {
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.scm]\nkind = \"serial_scm\"\ndevice = \"/dev/ttyUSB1\"\n"
      "[boards.ext]\nkind = \"i2c\"\nbus = \"scm\"\n[[boards.ext.devices]]\ntype = \"srf08\"\ntarget = \"extra:rear\"\n",
      "bad_config", "no extra sensor named 'rear'");
}

TEST(BoardConfig, I2cAddressOutOfRange) {
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.scm]\nkind = \"serial_scm\"\ndevice = \"/dev/ttyUSB1\"\n"
      "[boards.ext]\nkind = \"i2c\"\nbus = \"scm\"\n[[boards.ext.devices]]\ntype = \"srf08\"\naddress = 0xE0\n"
      "target = \"sonar:0\"\n",
      "bad_config", "boards.ext.devices[0].address: expected an integer in 3..119, got 224");
}

// Issue 12: a typo under a board table used to be ignored (the board ran on
// its defaults); every board table, its [pid] and each I2C device now
// refuses a key it does not know, naming the table and the key.
TEST(BoardConfig, UnknownKeyInABoardTableIsRefused) {
  expect_bad("[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\nbuad = 57600\n", "bad_config",
             "[boards.mcm] unknown key 'buad' (known: kind, device, baud, silence_timeout_ms, hello_timeout_ms, pid)");
  expect_bad("[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n[boards.mcm.pid]\nkp = 0.5\nkc = 1\n",
             "bad_config", "[boards.mcm.pid] unknown key 'kc' (known: kp, ki, kd)");
  expect_bad("[boards.drives]\nkind = \"can_drives\"\ninterface = \"can0\"\nleft = 3\n", "bad_config",
             "[boards.drives] unknown key 'left'");
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.scm]\nkind = \"serial_scm\"\ndevice = \"/dev/ttyUSB1\"\n"
      "[boards.ext]\nkind = \"i2c\"\nbus = \"scm\"\n[[boards.ext.devices]]\ntype = \"cmps12\"\ngain = 3\n",
      "bad_config", "[boards.ext.devices[0]] unknown key 'gain' (known: type, address, target, x_axis_bearing_deg)");
}

TEST(BoardConfig, CheckNamesTheFileAndTheCallersTablePath) {
  const toml::table root = toml::parse("[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\nspedd = 1\n");
  const toml::table& boards = *root["hal"]["boards"].as_table();
  auto r = hal::check_board_config(boards, hal::RobotDescription{}, "obms.toml", "hal.boards");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_config");
  EXPECT_EQ(r.error().message.rfind("obms.toml: [hal.boards.mcm] unknown key 'spedd' (known: kind, ", 0), 0u)
      << r.error().message;
  // A good table passes the check without opening the (absent) device.
  const toml::table good = toml::parse("[mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyOBMS-nothing\"\n");
  EXPECT_TRUE(hal::check_board_config(good, hal::RobotDescription{}, "obms.toml", "hal.boards"));
}

TEST(BoardConfig, MissingLinuxI2cBusIsReportedBeforeAnythingRuns) {
  expect_bad(
      "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n"
      "[boards.ext]\nkind = \"i2c\"\nbus = \"/dev/i2c-obms-none\"\n[[boards.ext.devices]]\ntype = \"cmps12\"\n",
      "no_device", "/dev/i2c-obms-none does not exist");
}

TEST(BoardConfigure, WrongDevicePathIsAClearErrorNamingBoardAndPath) {
  auto r = build("[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyOBMS-nothing\"\n");
  ASSERT_TRUE(r) << r.error().message;
  auto c = (*r)->configure();
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, "no_device");
  EXPECT_NE(c.error().message.find("mcm (/dev/ttyOBMS-nothing)"), std::string::npos) << c.error().message;
  EXPECT_EQ((*r)->state(), hal::State::unconfigured);
}

TEST(BoardConfigure, CanWithoutKernelSupportIsAClearError) {
  auto r = build("[boards.drives]\nkind = \"can_drives\"\ninterface = \"obmscan9\"\n");
  ASSERT_TRUE(r) << r.error().message;
  auto c = (*r)->configure();
  ASSERT_FALSE(c);
  EXPECT_TRUE(c.error().code == "no_can_support" || c.error().code == "no_device") << c.error().code;
  EXPECT_NE(c.error().message.find("obmscan9"), std::string::npos);
}
