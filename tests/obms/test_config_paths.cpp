// Issue 31: a config that travels, and `obms --check-config`'s checks.
// Relative paths in a config file are relative to the file's directory (the
// shipped config used to fail under systemd, whose working directory is /);
// check_startup finds what start-up would refuse without opening anything;
// config_warnings names the key of every valid but dangerous setting.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "obms/backends.hpp"
#include "obms/check_config.hpp"
#include "obms/config.hpp"
#include "tests/support/temp_dir.hpp"

namespace obms {
namespace {

namespace fs = std::filesystem;

// Whether one of `lines` contains `key` (a warning names its key).
bool names_key(const std::vector<std::string>& lines, const std::string& key) {
  for (const auto& l : lines) {
    if (l.find(key) != std::string::npos) return true;
  }
  return false;
}

// A config for the real robot on the network, tokens set: no warning.
Config robot_on_network() {
  Config c;
  c.hal.backend = "serial";
  c.server.listen_host = "0.0.0.0";
  c.auth.control_token = "c";
  c.auth.monitor_token = "m";
  c.server.monitor_may_estop = true;
  return c;
}

TEST(ConfigPaths, RelativePathsAreRelativeToTheFilesDirectory) {
  obms_test::TempDir dir("obms-paths");
  fs::create_directories(dir.dir() / "robot" / "worlds");
  fs::copy_file(std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json", dir.dir() / "robot" / "worlds" / "c.json");
  dir.write("robot/control.token", "s3cret\n", 0600);
  const std::string file = dir.write("robot/obms.toml",
                                     "[hal]\nworld = \"worlds/c.json\"\n"
                                     "[store]\ndb = \"data/rec.sqlite\"\n"
                                     "[model]\ndir = \"../models\"\n"
                                     "[auth]\ncontrol_token_file = \"control.token\"\n"
                                     "[mqtt]\ntls_ca_file = \"ca.pem\"\n",
                                     0644);
  // The test runs in the build tree: none of these exist relative to it.
  auto c = load_config(file);
  ASSERT_TRUE(c) << c.error().message;
  const std::string robot = (dir.dir() / "robot").string();
  EXPECT_EQ(c->hal.world, robot + "/worlds/c.json");
  EXPECT_EQ(c->store.db, robot + "/data/rec.sqlite");
  EXPECT_EQ(c->model.dir, dir.dir().string() + "/models");
  EXPECT_EQ(c->auth.control_token, "s3cret");  // read from robot/control.token
  EXPECT_EQ(c->mqtt.tls_ca_file, robot + "/ca.pem");
  EXPECT_TRUE(make_backend(*c)) << "the world file next to the config is found";
}

TEST(ConfigPaths, AbsolutePathsAndTextWithoutAFileStayAsWritten) {
  obms_test::TempDir dir("obms-paths");
  const std::string file = dir.write("obms.toml", "[store]\ndb = \"/var/lib/obms/x.sqlite\"\n[model]\ndir = \"~/m\"\n", 0644);
  auto c = load_config(file);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->store.db, "/var/lib/obms/x.sqlite");
  EXPECT_EQ(c->model.dir, "~/m");
  auto text = parse_config("[hal]\nworld = \"etc/worlds/corridor.json\"\n", "text");
  ASSERT_TRUE(text) << text.error().message;
  EXPECT_EQ(text->hal.world, "etc/worlds/corridor.json");
}

TEST(ConfigPaths, ABoardsRelativeDeviceIsRelativeToTheFile) {
  obms_test::TempDir dir("obms-paths");
  const std::string file = dir.write("obms.toml",
                                     "[hal]\nbackend = \"serial\"\n"
                                     "[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"robot.mcm\"\n"
                                     "[hal.boards.scm]\nkind = \"serial_scm\"\ndevice = \"/dev/ttyUSB1\"\n",
                                     0644);
  auto c = load_config(file);
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->hal.boards["mcm"]["device"].value_or(std::string()), dir.file("robot.mcm"));
  EXPECT_EQ(c->hal.boards["scm"]["device"].value_or(std::string()), "/dev/ttyUSB1");
}

// The bug of issue 31: the shipped config, loaded from another directory.
TEST(ConfigPaths, TheShippedConfigWorksFromAnyWorkingDirectory) {
  auto c = load_config(std::string(OBMS_SOURCE_DIR) + "/etc/obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(fs::exists(c->hal.world)) << c->hal.world;
  EXPECT_TRUE(check_startup(*c)) << check_startup(*c).error().message;
}

TEST(CheckConfig, TheSimulatorBackendIsWarnedAboutNamingTheKey) {
  Config c = robot_on_network();
  EXPECT_TRUE(config_warnings(c).empty()) << config_warnings(c).front();
  c.hal.backend = "sim";
  const auto w = config_warnings(c);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].rfind("hal.backend = \"sim\"", 0), 0u) << w[0];
}

TEST(CheckConfig, AuthOffBeyondLoopbackIsWarnedAboutNamingTheKey) {
  Config c = robot_on_network();
  c.auth.monitor_token.clear();
  EXPECT_TRUE(names_key(config_warnings(c), "auth.monitor_token_file"));
  c.auth.control_token.clear();  // no token at all: obms falls back to loopback
  EXPECT_TRUE(names_key(config_warnings(c), "server.listen = \"0.0.0.0\" with no [auth] token"));
  c.server.listen_host = "127.0.0.1";  // on loopback, no token is the intended default
  EXPECT_TRUE(config_warnings(c).empty());
}

TEST(CheckConfig, Ros2BeyondLoopbackIsWarnedAboutAsUnauthenticated) {
  Config c = robot_on_network();
  c.ros2.enabled = true;
  EXPECT_TRUE(names_key(config_warnings(c), "ros2.enabled = true on every interface: DDS has no authentication"));
  c.ros2.interfaces = {"192.168.1.20"};
  EXPECT_TRUE(names_key(config_warnings(c), "ros2.enabled = true: DDS has no authentication"));
  c.ros2.interfaces = {"127.0.0.1"};
  EXPECT_FALSE(names_key(config_warnings(c), "ros2."));
}

TEST(CheckConfig, Ros2CmdVelBeyondLoopbackIsWarnedAboutAsDrivableByAnyone) {
  Config c = robot_on_network();
  c.ros2.enabled = true;
  c.ros2.cmd_vel = true;
  c.ros2.interfaces = {"192.168.1.20"};
  EXPECT_TRUE(names_key(config_warnings(c), "ros2.cmd_vel = true: anyone who reaches ros2.interfaces can drive"));
  c.ros2.cmd_vel = false;
  EXPECT_FALSE(names_key(config_warnings(c), "ros2.cmd_vel"));
  c.ros2.cmd_vel = true;
  c.ros2.interfaces = {"127.0.0.1"};
  EXPECT_FALSE(names_key(config_warnings(c), "ros2."));
}

TEST(CheckConfig, MonitorsThatCannotStopTheRobotAreWarnedAbout) {
  Config c = robot_on_network();
  c.server.monitor_may_estop = false;
  EXPECT_TRUE(names_key(config_warnings(c), "server.monitor_may_estop = false"));
  c.server.max_clients = 1;  // one client at all: no one else watching
  EXPECT_FALSE(names_key(config_warnings(c), "server.monitor_may_estop"));
}

TEST(CheckConfig, MissingDeviceOrDatabaseDirectoryIsAnErrorNamingTheKey) {
  obms_test::TempDir dir("obms-check");
  auto c = parse_config("[hal]\nbackend = \"serial\"\n"
                        "[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"" + dir.file("no-such-tty") + "\"\n",
                        "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  auto r = check_startup(*c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "obms.toml: hal.boards.mcm.device: " + dir.file("no-such-tty") + ": No such file or directory");
  dir.write("tty", "", 0600);  // present (check_startup never opens it)
  c->hal.boards.insert_or_assign("mcm", toml::table{{"kind", "serial_mcm"}, {"device", dir.file("tty")}});
  EXPECT_TRUE(check_startup(*c)) << check_startup(*c).error().message;
  c->store.db = dir.file("missing/rec.sqlite");
  r = check_startup(*c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("store.db: "), std::string::npos) << r.error().message;
  EXPECT_FALSE(fs::exists(dir.file("missing"))) << "nothing created";
}

}  // namespace
}  // namespace obms
