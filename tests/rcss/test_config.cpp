// The user config: defaults, the documented example, every kind of bad
// input named precisely, environment overrides, token files.
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "rcss/config.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using obms_test::TempDir;

rcss::EnvLookup env_of(std::map<std::string, std::string> vars) {
  return [vars = std::move(vars)](const char* name) -> std::optional<std::string> {
    const auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

std::string error_of(const std::string& text) {
  auto r = rcss::parse_config(text, "rcss.toml");
  EXPECT_FALSE(r.ok()) << "accepted: " << text;
  return r.ok() ? std::string() : r.error().message;
}

TEST(Config, EmptyTextGivesDefaults) {
  auto r = rcss::parse_config("", "x");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->connect, "127.0.0.1:7411");
  EXPECT_FALSE(r->role.has_value());
  EXPECT_DOUBLE_EQ(r->resend_hz, 20.0);
  EXPECT_EQ(r->joystick.binding.deadman_button, 4);
}

TEST(Config, DocumentedExampleParsesAndStatesTheDefaults) {
  auto r = rcss::load_config_file(OBMS_SOURCE_DIR "/rcss/rcss.example.toml", true);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const rcss::RcssConfig d;
  EXPECT_EQ(r->connect, d.connect);
  EXPECT_EQ(r->token_file, "~/.config/rcss/control.token");
  EXPECT_EQ(r->monitor_token_file, d.monitor_token_file);
  EXPECT_EQ(r->role, d.role);
  EXPECT_EQ(r->resend_hz, d.resend_hz);
  EXPECT_EQ(r->joystick.device, d.joystick.device);
  EXPECT_EQ(r->joystick.binding.linear_axis, d.joystick.binding.linear_axis);
  EXPECT_EQ(r->joystick.binding.angular_axis, d.joystick.binding.angular_axis);
  EXPECT_EQ(r->joystick.binding.invert_linear, d.joystick.binding.invert_linear);
  EXPECT_EQ(r->joystick.binding.invert_angular, d.joystick.binding.invert_angular);
  EXPECT_EQ(r->joystick.binding.deadman_button, d.joystick.binding.deadman_button);
  EXPECT_EQ(r->joystick.api, d.joystick.api);
  EXPECT_EQ(r->joystick.evdev.linear_axis, d.joystick.evdev.linear_axis);
  EXPECT_EQ(r->joystick.evdev.angular_axis, d.joystick.evdev.angular_axis);
  EXPECT_EQ(r->joystick.evdev.invert_linear, d.joystick.evdev.invert_linear);
  EXPECT_EQ(r->joystick.evdev.invert_angular, d.joystick.evdev.invert_angular);
  EXPECT_EQ(r->joystick.evdev.deadman_button, d.joystick.evdev.deadman_button);
  EXPECT_EQ(r->joystick.evdev_options.default_axis_range.min, d.joystick.evdev_options.default_axis_range.min);
  EXPECT_EQ(r->joystick.evdev_options.default_axis_range.max, d.joystick.evdev_options.default_axis_range.max);
  EXPECT_EQ(r->joystick.evdev_options.default_axis_range.flat, d.joystick.evdev_options.default_axis_range.flat);
  EXPECT_EQ(r->teleop.shaping.deadzone, d.teleop.shaping.deadzone);
  EXPECT_EQ(r->teleop.shaping.expo, d.teleop.shaping.expo);
  EXPECT_EQ(r->teleop.limits.max_linear_m_s, d.teleop.limits.max_linear_m_s);
  EXPECT_EQ(r->teleop.limits.max_angular_rad_s, d.teleop.limits.max_angular_rad_s);
  EXPECT_EQ(r->teleop.limits.max_wheel_rad_s, d.teleop.limits.max_wheel_rad_s);
  EXPECT_EQ(r->keyboard.linear_step, d.keyboard.linear_step);
  EXPECT_EQ(r->keyboard.angular_step, d.keyboard.angular_step);
  EXPECT_EQ(r->monitor.telemetry_hz, d.monitor.telemetry_hz);
  EXPECT_EQ(r->monitor.reconnect_initial_s, d.monitor.reconnect_initial_s);
  EXPECT_EQ(r->monitor.reconnect_max_s, d.monitor.reconnect_max_s);
}

// Issue 15: evdev mapping by event code, the API choice and a FIFO's range.
TEST(Config, EvdevKeysAreReadAndCheckedByName) {
  auto r = rcss::parse_config(R"(
[joystick]
device = "/dev/input/event5"
api = "evdev"
[joystick.evdev]
linear_axis = 4
angular_axis = 3
invert_angular = false
deadman_button = 304
axis_min = 0
axis_max = 255
axis_flat = 8
)",
                              "rcss.toml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->joystick.api, rcss::JoystickApi::evdev);
  EXPECT_EQ(r->joystick.evdev.linear_axis, 4);
  EXPECT_EQ(r->joystick.evdev.angular_axis, 3);
  EXPECT_FALSE(r->joystick.evdev.invert_angular);
  EXPECT_EQ(r->joystick.evdev.deadman_button, 304);
  EXPECT_EQ(r->joystick.evdev_options.default_axis_range.max, 255);
  EXPECT_EQ(r->joystick.evdev_options.default_axis_range.flat, 8);
  EXPECT_EQ(error_of("[joystick]\napi = \"hid\"\n"),
            "rcss.toml: joystick.api: must be \"auto\", \"js\" or \"evdev\", got \"hid\"");
  EXPECT_EQ(error_of("[joystick.evdev]\ndeadman_button = 800\n"),
            "rcss.toml: joystick.evdev.deadman_button: expected an integer in 0..767, got 800");
  EXPECT_EQ(error_of("[joystick.evdev]\nlinear_axis = 0\n"),
            "rcss.toml: joystick.evdev.angular_axis: 0: must differ from linear_axis");
  EXPECT_EQ(error_of("[joystick.evdev]\naxis_min = 5\naxis_max = 5\n"),
            "rcss.toml: joystick.evdev.axis_max: 5: must be above axis_min (5)");
  EXPECT_EQ(error_of("[joystick.evdev]\nbutton = 1\n").rfind("rcss.toml: [joystick.evdev] unknown key 'button'", 0),
            0u);
}

TEST(Config, TeachButtonsAreReadOverTheDefaultsAndCheckedWhenRead) {
  auto r = rcss::parse_config("[joystick]\nteach_buttons = \"trial=9\"\n[joystick.evdev]\nteach_buttons = \"place=none\"\n", "x");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->joystick.teach_buttons, "trial=9");
  EXPECT_EQ(r->joystick.evdev_teach_buttons, "place=none");
  auto bad = rcss::parse_config("[joystick]\nteach_buttons = \"trial=4\"\n", "rcss.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("teach_buttons"), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("deadman"), std::string::npos) << bad.error().message;
}

TEST(Config, ValuesAreRead) {
  auto r = rcss::parse_config(R"(
connect = "robot.lab:9000"
role = "monitor"
resend_hz = 25
[joystick]
device = "/dev/input/js1"
linear_axis = 4
angular_axis = 3
invert_angular = false
deadman_button = 5
[teleop]
deadzone = 0.15
expo = 0.3
max_linear_m_s = 0.8
[keyboard]
linear_step = 0.25
[monitor]
telemetry_hz = 5
)", "x");
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->connect, "robot.lab:9000");
  EXPECT_EQ(r->role, rcss::Role::monitor);
  EXPECT_DOUBLE_EQ(r->resend_hz, 25.0);
  EXPECT_EQ(r->joystick.device, "/dev/input/js1");
  EXPECT_EQ(r->joystick.binding.linear_axis, 4);
  EXPECT_EQ(r->joystick.binding.angular_axis, 3);
  EXPECT_FALSE(r->joystick.binding.invert_angular);
  EXPECT_TRUE(r->joystick.binding.invert_linear);
  EXPECT_EQ(r->joystick.binding.deadman_button, 5);
  EXPECT_DOUBLE_EQ(r->teleop.shaping.deadzone, 0.15);
  EXPECT_DOUBLE_EQ(r->teleop.shaping.expo, 0.3);
  EXPECT_DOUBLE_EQ(r->teleop.limits.max_linear_m_s, 0.8);
  EXPECT_DOUBLE_EQ(r->keyboard.linear_step, 0.25);
  EXPECT_DOUBLE_EQ(r->monitor.telemetry_hz, 5.0);
}

TEST(Config, SyntaxErrorNamesFileAndLine) {
  const auto m = error_of("connect = \"a:1\"\n[joystick\n");
  EXPECT_EQ(m.rfind("rcss.toml:2:", 0), 0u) << m;
}

TEST(Config, UnknownKeysAreErrors) {
  // The one message of common::TomlTable: file, table, key, and what is known.
  EXPECT_EQ(error_of("[joystick]\ndeadman = 4\n"),
            "rcss.toml: [joystick] unknown key 'deadman' (known: device, api, linear_axis, angular_axis, invert_linear, "
            "invert_angular, deadman_button, evdev, teach_buttons)");
  EXPECT_EQ(error_of("colour = 1\n").rfind("rcss.toml: unknown key 'colour' (known: connect, ", 0), 0u);
  EXPECT_EQ(error_of("[monitor]\nrate_hz = 4\n").rfind("rcss.toml: [monitor] unknown key 'rate_hz'", 0), 0u);
}

TEST(Config, WrongTypesNameTheKey) {
  EXPECT_NE(error_of("[teleop]\ndeadzone = \"big\"\n").find("rcss.toml: teleop.deadzone: expected a number"),
            std::string::npos);
  EXPECT_NE(error_of("[joystick]\ninvert_linear = 1\n").find("invert_linear: expected true or false"),
            std::string::npos);
  EXPECT_NE(error_of("joystick = 3\n").find("joystick: expected a table"), std::string::npos);
  EXPECT_NE(error_of("[joystick]\nlinear_axis = 1.5\n").find("linear_axis: expected an integer"),
            std::string::npos);
}

TEST(Config, OutOfRangeValuesNameKeyAndValue) {
  EXPECT_NE(error_of("[joystick]\ndeadman_button = 300\n").find("joystick.deadman_button: expected an integer in 0..255, got 300"), std::string::npos);
  EXPECT_NE(error_of("[teleop]\ndeadzone = 1.0\n").find("deadzone = 1"), std::string::npos);
  EXPECT_NE(error_of("[teleop]\nmax_linear_m_s = -1\n").find("max_linear_m_s = -1"), std::string::npos);
  EXPECT_NE(error_of("resend_hz = 1\n").find("resend_hz: must be in [2, 200], got 1"), std::string::npos);
  EXPECT_NE(error_of("[teleop]\nexpo = nan\n").find("finite"), std::string::npos);
  EXPECT_NE(error_of("role = \"admin\"\n").find("\"admin\""), std::string::npos);
  EXPECT_NE(error_of("connect = \"nohost\"\n").find("HOST:PORT"), std::string::npos);
  EXPECT_NE(error_of("[joystick]\nlinear_axis = 0\nangular_axis = 0\n").find("must differ"), std::string::npos);
  EXPECT_NE(error_of("[monitor]\nreconnect_initial_s = 5\nreconnect_max_s = 1\n").find("monitor.reconnect_max_s: must be in [5, 3600], got 1"),
            std::string::npos);
}

TEST(Config, MissingFileGivesDefaultsUnlessRequired) {
  EXPECT_TRUE(rcss::load_config_file("/nonexistent/rcss.toml", false).ok());
  auto r = rcss::load_config_file("/nonexistent/rcss.toml", true);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("/nonexistent/rcss.toml"), std::string::npos);
}

// Issue 31: a config copied with its token keeps working from any directory.
TEST(Config, RelativePathsInAFileAreRelativeToItsDirectory) {
  TempDir dir("rcss-config");
  std::filesystem::create_directories(dir.dir() / "laptop");
  const std::string file = dir.write("laptop/rcss.toml",
                                     "token_file = \"robot1.token\"\nmonitor_token_file = \"~/m.token\"\n"
                                     "[joystick]\ndevice = \"/dev/input/js1\"\n",
                                     0644);
  auto r = rcss::load_config_file(file, true);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->token_file, dir.file("laptop/robot1.token"));
  EXPECT_EQ(r->monitor_token_file, "~/m.token");  // expanded from $HOME when used
  EXPECT_EQ(r->joystick.device, "/dev/input/js1");
  auto text = rcss::parse_config("token_file = \"robot1.token\"\n", "text");
  ASSERT_TRUE(text.ok());
  EXPECT_EQ(text->token_file, "robot1.token");
}

TEST(Config, DefaultPathFollowsEnvironment) {
  EXPECT_EQ(rcss::default_config_path(env_of({{"HOME", "/home/op"}})), "/home/op/.config/rcss/rcss.toml");
  EXPECT_EQ(rcss::default_config_path(env_of({{"HOME", "/home/op"}, {"XDG_CONFIG_HOME", "/xdg"}})),
            "/xdg/rcss/rcss.toml");
  EXPECT_EQ(rcss::default_config_path(env_of({{"HOME", "/h"}, {"RCSS_CONFIG", "/etc/r.toml"}})), "/etc/r.toml");
  EXPECT_FALSE(rcss::default_config_path(env_of({})).has_value());
}

TEST(Config, EnvironmentOverridesTheFile) {
  auto c = rcss::parse_config("connect = \"a:1\"\nrole = \"control\"\ntoken_file = \"/f\"\n", "x");
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(rcss::apply_env(*c, env_of({{"RCSS_CONNECT", "b:2"}, {"RCSS_ROLE", "monitor"},
                                          {"RCSS_TOKEN_FILE", "/g"}, {"RCSS_MONITOR_TOKEN_FILE", "/m"}}))
                  .ok());
  EXPECT_EQ(c->connect, "b:2");
  EXPECT_EQ(c->role, rcss::Role::monitor);
  EXPECT_EQ(c->token_file, "/g");
  EXPECT_EQ(c->monitor_token_file, "/m");
  auto bad = rcss::apply_env(*c, env_of({{"RCSS_ROLE", "boss"}}));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("RCSS_ROLE"), std::string::npos);
  bad = rcss::apply_env(*c, env_of({{"RCSS_CONNECT", "b:99999"}}));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("RCSS_CONNECT"), std::string::npos);
}

TEST(HostPort, Forms) {
  auto a = rcss::parse_host_port("robot:7411");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "robot");
  EXPECT_EQ(a->port, 7411);
  auto b = rcss::parse_host_port("[::1]:80");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->host, "::1");
  EXPECT_EQ(b->port, 80);
  EXPECT_FALSE(rcss::parse_host_port("robot").ok());
  EXPECT_FALSE(rcss::parse_host_port("robot:0").ok());
  EXPECT_FALSE(rcss::parse_host_port("robot:x1").ok());
  EXPECT_FALSE(rcss::parse_host_port(":80").ok());
  EXPECT_FALSE(rcss::parse_host_port("::1:80").ok());
}

TEST(TokenFile, ReadsTheFirstLineTrimmed) {
  TempDir dir("rcss-config");
  auto r = rcss::read_token_file(dir.write("t", "  s3cret \nsecond line\n"));
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(*r, "s3cret");
}

TEST(TokenFile, RefusesReadableByOthersEmptyAndMissing) {
  TempDir dir("rcss-config");
  const auto open_file = dir.write("open", "tok\n", 0644);
  auto r = rcss::read_token_file(open_file);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "token");
  EXPECT_EQ(r.error().message,
            "token file: " + open_file + " is readable by group or others (mode 0644); run: chmod 600 " + open_file);
  r = rcss::read_token_file(dir.write("empty", "\n"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("is empty"), std::string::npos);
  r = rcss::read_token_file(dir.file("missing"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("missing"), std::string::npos);
}

TEST(ExpandHome, LeadingTildeOnly) {
  const auto env = env_of({{"HOME", "/home/op"}});
  EXPECT_EQ(rcss::expand_home("~/t", env), "/home/op/t");
  EXPECT_EQ(rcss::expand_home("/a/~/t", env), "/a/~/t");
}

}  // namespace
