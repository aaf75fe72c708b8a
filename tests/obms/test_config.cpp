// obms/config: every table of obms.toml is read by common::TomlTable, so an
// unknown key anywhere is refused naming the file, the table and the key.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <sys/stat.h>

#include <cstdio>

#include "obms/config.hpp"
#include "tests/support/temp_dir.hpp"

namespace obms {
namespace {

std::string error_of(const std::string& text) {
  auto r = parse_config(text, "obms.toml");
  EXPECT_FALSE(r) << "accepted: " << text;
  if (r) return {};
  EXPECT_EQ(r.error().code, "bad_config");
  return r.error().message;
}

// Ranges are validate()'s (obms checks them at start-up, after the flags):
// `text` parses, and validate() refuses it; the message.
std::string invalid_of(const std::string& text) {
  auto c = parse_config(text, "obms.toml");
  EXPECT_TRUE(c) << c.error().message;
  if (!c) return {};
  auto v = validate(*c);
  EXPECT_FALSE(v) << "accepted: " << text;
  return v ? std::string() : v.error().message;
}

TEST(ObmsConfig, UnknownKeyInEachTableNamesFileTableAndKey) {
  EXPECT_EQ(error_of("[server]\nlisen = \"127.0.0.1:7411\"\n").rfind("obms.toml: [server] unknown key 'lisen' (known: listen, ",
                                                                  0),
            0u);
  EXPECT_EQ(error_of("[store]\ndatabase = \"x.db\"\n"),
            "obms.toml: [store] unknown key 'database' (known: db, auto_session, max_page_count, "
            "retry_attempts, retry_initial_backoff_ms, retry_max_backoff_ms)");
  EXPECT_EQ(error_of("[log]\nlevl = \"debug\"\n"), "obms.toml: [log] unknown key 'levl' (known: level)");
  EXPECT_EQ(error_of("[hal]\nbackned = \"sim\"\n").rfind("obms.toml: [hal] unknown key 'backned'", 0), 0u);
  EXPECT_EQ(error_of("[servr]\n").rfind("obms.toml: unknown key 'servr' (known: server, ", 0), 0u);
}

TEST(ObmsConfig, BadListenAddressNamesFileAndKey) {
  // Found by tools/fuzz_config: the message named neither file nor key.
  EXPECT_EQ(error_of("[server]\nlisten = \"[::1:99999\"\n"),
            "obms.toml: server.listen: listen address '[::1:99999': expected [IPV6]:PORT");
  EXPECT_EQ(error_of("[server]\nlisten = \"host:70000\"\n"),
            "obms.toml: server.listen: listen address 'host:70000': port must be 0..65535");
}

TEST(ObmsConfig, UnknownKeyInTheHalRobotTableIsRefused) {
  EXPECT_EQ(error_of("[hal.robot]\nwheel_radius = 0.1\n").rfind("obms.toml: [hal.robot] unknown key 'wheel_radius'", 0),
            0u);
  EXPECT_EQ(error_of("[hal.robot]\n[[hal.robot.sonars]]\nangle_deg = 0\nrange_m = 2\n")
                .rfind("obms.toml: [hal.robot.sonars[0]] unknown key 'range_m'", 0),
            0u);
}

// Issue 12: a typo under [hal.boards.*] used to be ignored and the board ran
// on a default (here the baud rate); it is refused at load time, even when
// the backend is not the boards one.
TEST(ObmsConfig, UnknownKeyInABoardTableIsRefusedAtLoad) {
  const std::string mcm = "[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n";
  EXPECT_EQ(error_of("[hal]\nbackend = \"serial\"\n" + mcm + "buad = 9600\n")
                .rfind("obms.toml: [hal.boards.mcm] unknown key 'buad' (known: kind, device, baud, ", 0),
            0u);
  EXPECT_EQ(error_of(mcm + "[hal.boards.mcm.pid]\nkp = 0.1\nkpp = 1\n"),
            "obms.toml: [hal.boards.mcm.pid] unknown key 'kpp' (known: kp, ki, kd)");
  EXPECT_EQ(error_of(mcm + "baud = 12345\n").rfind("obms.toml: hal.boards.mcm.baud: 12345 is not supported", 0), 0u);
  auto good = parse_config("[hal]\nbackend = \"serial\"\n" + mcm, "obms.toml");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_NE(good->hal.boards.get("mcm"), nullptr);
}

TEST(ObmsConfig, WrongTypesAndRangesNameTheDottedKey) {
  EXPECT_EQ(error_of("[control]\nrate_hz = \"fast\"\n"), "obms.toml: control.rate_hz: expected a number, got a string");
  EXPECT_EQ(error_of("[store]\nmax_page_count = -1\n"),
            "obms.toml: store.max_page_count: expected an integer in 0..9223372036854775807, got -1");
  EXPECT_EQ(error_of("[server]\nmax_clients = -3\n").rfind("obms.toml: server.max_clients: expected an integer in 0..", 0),
            0u);
  EXPECT_EQ(error_of("log = 3\n"), "obms.toml: log: expected a table, got an integer");
}

// [learning] compass_reference: the world's (default) or each run's start.
TEST(ObmsConfig, CompassReferenceIsReadAndChecked) {
  auto world = parse_config("[learning]\ninputs = \"sonar+compass\"\n", "obms.toml");
  ASSERT_TRUE(world) << world.error().message;
  EXPECT_FALSE(world->learning.compass_from_start);
  auto start = parse_config("[learning]\ninputs = \"sonar+compass\"\ncompass_reference = \"start\"\n", "obms.toml");
  ASSERT_TRUE(start) << start.error().message;
  EXPECT_TRUE(start->learning.compass_from_start);
  EXPECT_EQ(error_of("[learning]\ninputs = \"sonar+compass\"\ncompass_reference = \"north\"\n"),
            "obms.toml: learning.compass_reference: must be \"world\" or \"start\", got \"north\"");
  EXPECT_NE(error_of("[learning]\ncompass_reference = \"start\"\n").find("inputs is \"sonar\""), std::string::npos);
}

// Issue 15: the control thread's real-time setup in [control].
TEST(ObmsConfig, RealtimeSetupIsOffByDefault) {
  auto c = parse_config("", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->control.realtime_priority, 0);
  EXPECT_FALSE(c->control.lock_memory);
  EXPECT_TRUE(c->control.cpu_affinity.empty());
}

TEST(ObmsConfig, RealtimeSetupIsRead) {
  auto c = parse_config("[control]\nrealtime_priority = 80\nlock_memory = true\ncpu_affinity = [1, 0]\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->control.realtime_priority, 80);
  EXPECT_TRUE(c->control.lock_memory);
  EXPECT_EQ(c->control.cpu_affinity, (std::vector<int>{1, 0}));
  EXPECT_TRUE(validate(*c));
}

// Issue 33: the io thread's SCHED_FIFO, below the control thread's.
TEST(ObmsConfig, IoRealtimePriorityIsReadAndMustStayBelowTheControlThreads) {
  auto off = parse_config("", "obms.toml");
  ASSERT_TRUE(off) << off.error().message;
  EXPECT_EQ(off->control.io_realtime_priority, 0);
  auto c = parse_config("[control]\nrealtime_priority = 50\nio_realtime_priority = 40\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->control.io_realtime_priority, 40);
  auto alone = parse_config("[control]\nio_realtime_priority = 40\n", "obms.toml");
  ASSERT_TRUE(alone) << alone.error().message;
  EXPECT_EQ(alone->control.io_realtime_priority, 40);
  EXPECT_EQ(error_of("[control]\nrealtime_priority = 50\nio_realtime_priority = 50\n"),
            "obms.toml: control.io_realtime_priority: must be below realtime_priority (50), got 50: the io thread "
            "must never preempt the control thread's tick");
  EXPECT_EQ(error_of("[control]\nio_realtime_priority = 100\n"),
            "obms.toml: control.io_realtime_priority: expected an integer in 0..99, got 100");
}

TEST(ObmsConfig, RealtimeSetupValuesAreCheckedNamingTheKey) {
  EXPECT_EQ(error_of("[control]\nrealtime_priority = 100\n"),
            "obms.toml: control.realtime_priority: expected an integer in 0..99, got 100");
  EXPECT_EQ(error_of("[control]\nrealtime_priority = -1\n"),
            "obms.toml: control.realtime_priority: expected an integer in 0..99, got -1");
  EXPECT_EQ(error_of("[control]\nrealtime_priority = 50.5\n"),
            "obms.toml: control.realtime_priority: expected an integer, got a number");
  EXPECT_EQ(error_of("[control]\nlock_memory = 1\n"), "obms.toml: control.lock_memory: expected true or false, got an integer");
  EXPECT_EQ(error_of("[control]\ncpu_affinity = 1\n"), "obms.toml: control.cpu_affinity: expected an array, got an integer");
  EXPECT_EQ(error_of("[control]\ncpu_affinity = [0, \"1\"]\n"),
            "obms.toml: control.cpu_affinity: element 1: expected an integer CPU number, got a string");
  EXPECT_EQ(error_of("[control]\ncpu_affinity = [-1]\n"),
            "obms.toml: control.cpu_affinity: element 0: expected a CPU number in 0..1023, got -1");
  EXPECT_EQ(error_of("[control]\ncpu_affinity = [1024]\n"),
            "obms.toml: control.cpu_affinity: element 0: expected a CPU number in 0..1023, got 1024");
  EXPECT_EQ(error_of("[control]\ncpu_affinity = [0, 1, 0]\n"),
            "obms.toml: control.cpu_affinity: element 2: CPU 0 is listed twice");
  EXPECT_EQ(error_of("[control]\nrealtime_prio = 10\n").rfind("obms.toml: [control] unknown key 'realtime_prio' (known: ", 0),
            0u);
}

// Issue 15: the store's lock retries come from [store], bounded.
TEST(ObmsConfig, StoreRetryKeysAreReadAndBounded) {
  auto good = parse_config("[store]\nretry_attempts = 2\nretry_initial_backoff_ms = 5\nretry_max_backoff_ms = 50\n",
                           "obms.toml");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ(good->store.retry_attempts, 2);
  EXPECT_EQ(good->store.retry_initial_backoff_ms, 5);
  EXPECT_EQ(good->store.retry_max_backoff_ms, 50);
  EXPECT_EQ(error_of("[store]\nretry_attempts = 100\n"),
            "obms.toml: store.retry_attempts: expected an integer in 0..20, got 100");
  EXPECT_EQ(error_of("[store]\nretry_initial_backoff_ms = 500\nretry_max_backoff_ms = 100\n")
                .find("retry_max_backoff_ms"),
            std::string("obms.toml: store.").size());
}

TEST(ObmsConfig, FoxgloveBridgeIsOffByDefaultAndRead) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->foxglove.enabled);
  EXPECT_EQ(d->foxglove.listen_host, "127.0.0.1");
  EXPECT_EQ(d->foxglove.listen_port, 8765);
  auto c = parse_config("[foxglove]\nenabled = true\nlisten = \"[::1]:9000\"\nrate_hz = 10.0\nqueue_messages = 8\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->foxglove.enabled);
  EXPECT_EQ(c->foxglove.listen_host, "::1");
  EXPECT_EQ(c->foxglove.listen_port, 9000);
  EXPECT_EQ(c->foxglove.rate_hz, 10.0);
  EXPECT_EQ(c->foxglove.queue_messages, 8u);
  Config flag;
  ASSERT_TRUE(apply_foxglove_listen(flag, "0.0.0.0:8766"));
  EXPECT_TRUE(flag.foxglove.enabled);
  EXPECT_EQ(flag.foxglove.listen_host, "0.0.0.0");
  EXPECT_FALSE(apply_foxglove_listen(flag, "nohost"));
}

TEST(ObmsConfig, FoxgloveBridgeValuesAreCheckedNamingTheKey) {
  EXPECT_EQ(error_of("[foxglove]\nlistn = \"x\"\n").rfind("obms.toml: [foxglove] unknown key 'listn' (known: enabled, listen", 0),
            0u);
  EXPECT_EQ(error_of("[foxglove]\nlisten = \"host:99999\"\n"),
            "obms.toml: foxglove.listen: listen address 'host:99999': port must be 0..65535");
  EXPECT_NE(invalid_of("[foxglove]\nrate_hz = -1.0\n").find("foxglove.rate_hz"), std::string::npos);
  EXPECT_NE(invalid_of("[foxglove]\nqueue_messages = 0\n").find("foxglove.queue_messages"), std::string::npos);
  EXPECT_NE(invalid_of("[foxglove]\nmax_message_bytes = 10\n").find("foxglove.max_message_bytes"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nsonar_horizon_m = -2.0\n").find("sonar_horizon_m"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nprogress_m = -1.0\n").find("learning.progress_m"), std::string::npos);
  EXPECT_NE(error_of("[learning]\ntarget = \"raw\"\n").find("learning.target"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nkernel = \"avx\"\n").find("learning.kernel"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nprogress_m = 20000.0\n").find("learning.progress_m"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nstop_threshold = 1.5\n").find("learning.stop_threshold"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nstop_neighbours = 100\n").find("learning.stop_neighbours"), std::string::npos);
  EXPECT_NE(error_of("[learning]\nstop_neutral_rad_s = -1.0\n").find("learning.stop_neutral_rad_s"), std::string::npos);
  EXPECT_NE(error_of("[foxglove]\nenabled = 1\n").find("foxglove"), std::string::npos);
}

// The stop output (issue 28): off by default, read when asked for.
TEST(ObmsConfig, StopOutputIsOffByDefaultAndRead) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->learning.stop_output);
  EXPECT_EQ(d->learning.stop_neighbours, 0u);
  auto c = parse_config("[learning]\nstop_output = true\nstop_threshold = 0.4\nstop_neighbours = 10\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->learning.stop_output);
  EXPECT_EQ(c->learning.stop_threshold, 0.4);
  EXPECT_EQ(c->learning.stop_neighbours, 10u);
}

// What one watcher may make the bridge do (issue 27): read, and bounded.
TEST(ObmsConfig, FoxgloveLimitsAreReadAndChecked) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->foxglove.max_subscriptions, 256u);
  EXPECT_EQ(d->foxglove.max_subscriptions_per_op, 256u);
  EXPECT_EQ(d->foxglove.tick_messages_per_client, 64u);
  EXPECT_EQ(d->foxglove.tick_bytes_per_client, 262144u);
  EXPECT_EQ(d->foxglove.tick_budget_ms, 10.0);
  EXPECT_EQ(d->foxglove.idle_timeout_s, 30.0);
  auto c = parse_config("[foxglove]\nmax_subscriptions = 8\nmax_subscriptions_per_op = 4\ntick_messages_per_client = 2\n"
                        "tick_bytes_per_client = 8192\ntick_budget_ms = 2.5\nidle_timeout_s = 1.0\n",
                        "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->foxglove.max_subscriptions, 8u);
  EXPECT_EQ(c->foxglove.max_subscriptions_per_op, 4u);
  EXPECT_EQ(c->foxglove.tick_messages_per_client, 2u);
  EXPECT_EQ(c->foxglove.tick_bytes_per_client, 8192u);
  EXPECT_EQ(c->foxglove.tick_budget_ms, 2.5);
  EXPECT_EQ(c->foxglove.idle_timeout_s, 1.0);
  EXPECT_TRUE(validate(*c));
  EXPECT_EQ(invalid_of("[foxglove]\nmax_subscriptions = 0\n"), "obms.toml: foxglove.max_subscriptions: must be in [1, 65536]");
  EXPECT_NE(invalid_of("[foxglove]\nmax_subscriptions_per_op = 70000\n").find("foxglove.max_subscriptions_per_op"),
            std::string::npos);
  EXPECT_NE(invalid_of("[foxglove]\ntick_messages_per_client = 0\n").find("foxglove.tick_messages_per_client"),
            std::string::npos);
  EXPECT_NE(invalid_of("[foxglove]\ntick_bytes_per_client = 100\n").find("foxglove.tick_bytes_per_client"),
            std::string::npos);
  EXPECT_EQ(invalid_of("[foxglove]\ntick_budget_ms = 0.0\n"), "obms.toml: foxglove.tick_budget_ms: must be in [0.1, 1000] ms");
  EXPECT_NE(invalid_of("[foxglove]\nidle_timeout_s = 0.1\n").find("foxglove.idle_timeout_s"), std::string::npos);
}

// MQTT strings (topic levels, client id, user name) with a control
// character or invalid UTF-8 used to fail later as "cannot create a client
// (libmosquitto)"; now the configuration names the key and the problem.
TEST(ObmsConfig, Ros2IsOffByDefaultAndReadWithItsValuesChecked) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->ros2.enabled);
  EXPECT_EQ(d->ros2.domain_id, 0);
  EXPECT_TRUE(d->ros2.interfaces.empty());
  auto c = parse_config("[ros2]\nenabled = true\ndomain_id = 42\ninterfaces = [\"127.0.0.1\", \"10.0.0.7\"]\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->ros2.enabled);
  EXPECT_EQ(c->ros2.domain_id, 42);
  EXPECT_EQ(c->ros2.interfaces, (std::vector<std::string>{"127.0.0.1", "10.0.0.7"}));
  EXPECT_NE(error_of("[ros2]\ndomain_id = 233\n").find("domain_id"), std::string::npos);
  EXPECT_NE(error_of("[ros2]\ndomain_id = -1\n").find("0..232"), std::string::npos);
  const std::string bad = error_of("[ros2]\ninterfaces = [\"eth0\"]\n");
  EXPECT_NE(bad.find("interfaces"), std::string::npos) << bad;
  EXPECT_NE(bad.find("\"eth0\""), std::string::npos) << bad;
  EXPECT_NE(error_of("[ros2]\ninterfaces = [7]\n").find("IPv4 address string"), std::string::npos);
}

TEST(ObmsConfig, Ros2CmdVelIsOffByDefaultAndNeverSilentlyIgnored) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->ros2.cmd_vel);
  EXPECT_FALSE(d->ros2.allow_takeover);
  auto c = parse_config("[ros2]\nenabled = true\ncmd_vel = true\nallow_takeover = true\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->ros2.cmd_vel);
  EXPECT_TRUE(c->ros2.allow_takeover);
  // Keys that would do nothing are refused, naming the key and what it needs.
  const std::string off = error_of("[ros2]\ncmd_vel = true\n");
  EXPECT_NE(off.find("cmd_vel"), std::string::npos) << off;
  EXPECT_NE(off.find("enabled = true"), std::string::npos) << off;
  const std::string no_cmd_vel = error_of("[ros2]\nenabled = true\nallow_takeover = true\n");
  EXPECT_NE(no_cmd_vel.find("allow_takeover"), std::string::npos) << no_cmd_vel;
  EXPECT_NE(no_cmd_vel.find("cmd_vel = true"), std::string::npos) << no_cmd_vel;
  const std::string server = error_of(
      "[server]\nallow_takeover = false\n[ros2]\nenabled = true\ncmd_vel = true\nallow_takeover = true\n");
  EXPECT_NE(server.find("[server] allow_takeover"), std::string::npos) << server;
}

TEST(ObmsConfig, MqttStringsMustBeUtf8WithoutControlCharacters) {
  EXPECT_EQ(invalid_of("[mqtt]\nname = \"r\\tx\"\n"),
            "obms.toml: mqtt.name: must not contain control characters (U+0009 at offset 1)");
  EXPECT_EQ(invalid_of("[mqtt]\ntopic_prefix = \"fleet\\u0000\"\n"),
            "obms.toml: mqtt.topic_prefix: must not contain control characters (U+0000 at offset 5)");
  EXPECT_EQ(invalid_of("[mqtt]\nusername = \"a\\u0085\"\n"),
            "obms.toml: mqtt.username: must not contain control characters (U+0085 at offset 1)");
  // Invalid UTF-8 cannot be written in TOML; `--name` (or any caller) can.
  auto c = parse_config("", "obms.toml");
  ASSERT_TRUE(c);
  for (const char* bad : {"\xff", "r\xc3", "\xc0\xafx", "\xed\xa0\x80"}) {
    c->mqtt.name = bad;
    auto v = validate(*c);
    ASSERT_FALSE(v) << "accepted: " << bad;
    EXPECT_NE(v.error().message.find("mqtt.name: is not valid UTF-8 (byte 0x"), std::string::npos) << v.error().message;
  }
  c->mqtt.name = "robot-\xc3\xa9t\xc3\xa9";  // UTF-8 beyond ASCII is fine
  EXPECT_TRUE(validate(*c));
}

TEST(ObmsConfig, MqttIsOffByDefaultAndRead) {
  auto d = parse_config("", "obms.toml");
  ASSERT_TRUE(d);
  EXPECT_FALSE(d->mqtt.enabled);
  auto c = parse_config("[mqtt]\nenabled = true\nbroker = \"broker.lab:8883\"\nname = \"r7\"\ntelemetry_rate_hz = 2.0\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->mqtt.broker_host, "broker.lab");
  EXPECT_EQ(c->mqtt.broker_port, 8883);
  EXPECT_EQ(c->mqtt.name, "r7");
  EXPECT_TRUE(validate(*c)) << validate(*c).error().message;
  Config flag;
  ASSERT_TRUE(apply_mqtt_broker(flag, "[::1]:1883"));
  EXPECT_TRUE(flag.mqtt.enabled);
  EXPECT_EQ(flag.mqtt.broker_host, "::1");
}

TEST(ObmsConfig, MqttValuesAndPasswordFileAreChecked) {
  EXPECT_EQ(error_of("[mqtt]\nbrokr = \"x:1\"\n").rfind("obms.toml: [mqtt] unknown key 'brokr' (known: enabled, broker", 0), 0u);
  EXPECT_NE(invalid_of("[mqtt]\nname = \"a/b\"\n").find("mqtt.name"), std::string::npos);
  EXPECT_NE(invalid_of("[mqtt]\ntopic_prefix = \"obms/#\"\n").find("mqtt.topic_prefix"), std::string::npos);
  EXPECT_NE(invalid_of("[mqtt]\nkeepalive_s = 1.0\n").find("mqtt.keepalive_s"), std::string::npos);
  EXPECT_NE(invalid_of("[mqtt]\ntls_cert_file = \"c.pem\"\n").find("mqtt.tls_cert_file"), std::string::npos);
  EXPECT_NE(invalid_of("[mqtt]\nreconnect_min_s = 5.0\nreconnect_max_s = 1.0\n").find("mqtt.reconnect_min_s"), std::string::npos);
  // The password file: readable by others is refused, 0600 is read.
  const std::string dir = ::testing::TempDir();
  const std::string open = dir + "/obms-mqtt-open.pw", closed = dir + "/obms-mqtt-closed.pw";
  for (const auto& f : {open, closed}) {
    FILE* out = std::fopen(f.c_str(), "w");
    ASSERT_NE(out, nullptr);
    std::fputs("s3cret\n", out);
    std::fclose(out);
  }
  ASSERT_EQ(::chmod(open.c_str(), 0644), 0);
  ASSERT_EQ(::chmod(closed.c_str(), 0600), 0);
  EXPECT_NE(error_of("[mqtt]\nusername = \"u\"\npassword_file = \"" + open + "\"\n")
                .find("readable by group or others (mode 0644); run: chmod 600 " + open),
            std::string::npos);
  auto ok = parse_config("[mqtt]\nusername = \"u\"\npassword_file = \"" + closed + "\"\n", "obms.toml");
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->mqtt.password, "s3cret");
  std::remove(open.c_str());
  std::remove(closed.c_str());
}

// Issue 27: a token file others could read was accepted while the MQTT
// password file in the same mode was refused. Every secret is checked alike.
TEST(ObmsConfig, TokenFilesReadableByOthersAreRefused) {
  obms_test::TempDir dir("obms-config");
  const std::string open = dir.write("open.token", "s3cret\n", 0644);
  const std::string closed = dir.write("closed.token", "s3cret\n", 0600);
  for (const char* key : {"control_token_file", "monitor_token_file"}) {
    EXPECT_EQ(error_of(std::string("[auth]\n") + key + " = \"" + open + "\"\n"),
              "obms.toml: auth." + std::string(key) + ": " + open +
                  " is readable by group or others (mode 0644); run: chmod 600 " + open);
    auto ok = parse_config(std::string("[auth]\n") + key + " = \"" + closed + "\"\n", "obms.toml");
    ASSERT_TRUE(ok) << ok.error().message;
  }
  auto ok = parse_config("[auth]\ncontrol_token_file = \"" + closed + "\"\n", "obms.toml");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->auth.control_token, "s3cret");
}

TEST(ObmsConfig, TlsKeyReadableByOthersIsRefused) {
  obms_test::TempDir dir("obms-config");
  const std::string open = dir.write("client.key", "key\n", 0640);
  const std::string closed = dir.write("closed.key", "key\n", 0600);
  EXPECT_EQ(error_of("[mqtt]\ntls_ca_file = \"ca.pem\"\ntls_cert_file = \"c.pem\"\ntls_key_file = \"" + open + "\"\n"),
            "obms.toml: mqtt.tls_key_file: " + open + " is readable by group or others (mode 0640); run: chmod 600 " + open);
  auto ok = parse_config("[mqtt]\ntls_ca_file = \"ca.pem\"\ntls_cert_file = \"c.pem\"\ntls_key_file = \"" + closed + "\"\n",
                         "obms.toml");
  EXPECT_TRUE(ok) << ok.error().message;
}

// Issue 27: a bad level was reported by main() naming neither file nor key.
TEST(ObmsConfig, BadLogLevelNamesFileKeyAndTheLevels) {
  EXPECT_EQ(error_of("[log]\nlevel = \"verbose\"\n"),
            "obms.toml: log.level: 'verbose' is not one of trace, debug, info, warn, error, off");
  auto ok = parse_config("[log]\nlevel = \"debug\"\n", "obms.toml");
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->log_level, "debug");
}

// Issue 29: anyone watching can stop the robot unless the file says otherwise.
TEST(Config, MonitorsMayEstopByDefault) {
  EXPECT_TRUE(Config{}.server.monitor_may_estop);
  auto c = parse_config("[server]\nlisten = \"127.0.0.1:7411\"\n", "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->server.monitor_may_estop);
  auto off = parse_config("[server]\nmonitor_may_estop = false\n", "obms.toml");
  ASSERT_TRUE(off) << off.error().message;
  EXPECT_FALSE(off->server.monitor_may_estop);
}

}  // namespace
}  // namespace obms
