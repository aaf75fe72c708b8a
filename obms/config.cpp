#include "obms/config.hpp"

#include <arpa/inet.h>

#include "common/logging.hpp"
#include "common/paths.hpp"
#include "common/private_file.hpp"
#include "common/toml_reader.hpp"
#include "hal/boards/board_robot.hpp"
#include "hal/config/robot_config.hpp"

#include <cmath>
#include <tuple>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

namespace obms {

namespace {

// What makes `text` unfit for an MQTT UTF-8 string (a topic level, the
// client id, the user name), or "": invalid UTF-8, or a control character
// (U+0000..U+001F, U+007F..U+009F, which MQTT and libmosquitto refuse).
std::string mqtt_text_problem(std::string_view text) {
  char hex[8];
  for (std::size_t i = 0; i < text.size();) {
    const auto b = static_cast<unsigned char>(text[i]);
    std::size_t len = b < 0x80 ? 1 : (b >> 5) == 0x6 ? 2 : (b >> 4) == 0xe ? 3 : (b >> 3) == 0x1e ? 4 : 0;
    std::uint32_t cp = len == 1 ? b : len == 2 ? (b & 0x1fu) : len == 3 ? (b & 0x0fu) : (b & 0x07u);
    bool ok = len != 0 && i + len <= text.size();
    for (std::size_t k = 1; ok && k < len; ++k) {
      const auto c = static_cast<unsigned char>(text[i + k]);
      ok = (c & 0xc0u) == 0x80u;
      cp = (cp << 6) | (c & 0x3fu);
    }
    // Overlong forms, surrogates and code points beyond U+10FFFF are not UTF-8.
    if (ok) ok = !((len == 2 && cp < 0x80) || (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000) ||
                   (cp >= 0xd800 && cp <= 0xdfff) || cp > 0x10ffff);
    if (!ok) {
      std::snprintf(hex, sizeof hex, "0x%02x", b);
      return "is not valid UTF-8 (byte " + std::string(hex) + " at offset " + std::to_string(i) + ")";
    }
    if (cp < 0x20 || (cp >= 0x7f && cp <= 0x9f)) {
      std::snprintf(hex, sizeof hex, "%04X", static_cast<unsigned>(cp));
      return "must not contain control characters (U+" + std::string(hex) + " at offset " + std::to_string(i) + ")";
    }
    i += len;
  }
  return "";
}

common::Error bad(std::string_view source, std::string_view key, std::string_view what) {
  return common::fail("bad_config", std::string(source) + ": " + std::string(key) + ": " + std::string(what));
}

using common::TomlTable;

// An address key (HOST:PORT) of a table, if present, into host and port;
// errors name the file and the dotted key.
common::Result<void> get_address(const TomlTable& t, const char* key, std::string_view source, std::string_view dotted,
                                 std::string& host, std::uint16_t& port) {
  std::string text;
  COMMON_TRY(t.get(key, text));
  if (text.empty()) return {};
  auto hp = split_host_port(text);
  if (!hp) return bad(source, dotted, hp.error().message);
  host = hp->first;
  port = hp->second;
  return {};
}

std::string read_token_file(const std::string& path, std::string_view source, std::string_view key,
                            std::optional<common::Error>& error) {
  if (auto r = common::check_private_file(path, key, "bad_config"); !r) {
    error = common::fail("bad_config", std::string(source) + ": " + r.error().message);
    return {};
  }
  std::ifstream in(path);
  if (!in) {
    error = bad(source, key, "cannot read token file " + path);
    return {};
  }
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  if (s.empty()) error = bad(source, key, "token file " + path + " is empty");
  return s;
}

// [teaching] (DART-style perturbation while teaching), strictly: unknown
// keys and out-of-range values are errors naming file, table and key.
common::Result<void> parse_teaching(const TomlTable& t, TeachingConfig& out) {
  COMMON_TRY(t.only({"perturb_turn", "perturb_tau_s", "perturb_max", "perturb_seed"}));
  COMMON_TRY(t.get("perturb_turn", out.perturb_turn));
  COMMON_TRY(t.get("perturb_tau_s", out.perturb_tau_s));
  if (t.contains("perturb_max")) {
    double max = 0.0;
    COMMON_TRY(t.get("perturb_max", max));
    out.perturb_max = max;
  }
  COMMON_TRY(t.get("perturb_seed", out.perturb_seed));
  if (auto r = check_teaching(out); !r) {
    return common::fail("bad_config", t.origin().file + ": teaching." + r.error().message);
  }
  return {};
}

// [control] cpu_affinity: an array of distinct CPU numbers. Checked here
// against what a cpu_set_t can hold; whether this machine has them is
// check_cpu_affinity's job at start-up (obms/realtime.hpp).
common::Result<void> parse_cpu_affinity(const TomlTable& t, std::vector<int>& out) {
  auto array = t.array("cpu_affinity");
  if (!array) return std::move(array).error();
  if (*array == nullptr) return {};
  std::vector<int> cpus;
  std::set<int> seen;
  for (std::size_t i = 0; i < (*array)->size(); ++i) {
    const toml::node& n = *(*array)->get(i);
    const std::string where = "element " + std::to_string(i) + ": ";
    if (!n.is_integer()) {
      return t.error("cpu_affinity", where + "expected an integer CPU number, got " + common::toml_type_name(n));
    }
    const std::int64_t cpu = n.value<std::int64_t>().value_or(-1);
    if (cpu < 0 || cpu > ControlConfig::kMaxCpu) {
      return t.error("cpu_affinity", where + "expected a CPU number in 0.." + std::to_string(ControlConfig::kMaxCpu) +
                                         ", got " + std::to_string(cpu));
    }
    if (!seen.insert(static_cast<int>(cpu)).second) {
      return t.error("cpu_affinity", where + "CPU " + std::to_string(cpu) + " is listed twice");
    }
    cpus.push_back(static_cast<int>(cpu));
  }
  out = std::move(cpus);
  return {};
}

// [ros2] interfaces: an array of IPv4 addresses (what Fast DDS's interface
// allow-list takes).
common::Result<void> parse_ros2_interfaces(const TomlTable& t, std::vector<std::string>& out) {
  auto array = t.array("interfaces");
  if (!array) return std::move(array).error();
  if (*array == nullptr) return {};
  std::vector<std::string> addresses;
  for (std::size_t i = 0; i < (*array)->size(); ++i) {
    const toml::node& n = *(*array)->get(i);
    const std::string where = "element " + std::to_string(i) + ": ";
    if (!n.is_string()) {
      return t.error("interfaces", where + "expected an IPv4 address string, got " + common::toml_type_name(n));
    }
    const std::string a = n.value<std::string>().value_or("");
    in_addr parsed{};
    if (inet_pton(AF_INET, a.c_str(), &parsed) != 1) {
      return t.error("interfaces", where + "expected an IPv4 address such as 192.168.1.20, got \"" + a + "\"");
    }
    addresses.push_back(a);
  }
  out = std::move(addresses);
  return {};
}

// A section of the root table: absent = empty, not a table = error.
#define OBMS_SECTION(var, parent, key) \
  auto var##_r = (parent).table(key);  \
  if (!var##_r) return std::move(var##_r).error(); \
  const TomlTable& var = *var##_r

}  // namespace

const char* to_string(ClockKind k) noexcept { return k == ClockKind::real ? "real" : "lockstep"; }

common::Result<Config> parse_config(std::string_view toml_text, std::string_view source, const std::string& base_dir) {
  const common::TomlOrigin origin{std::string(source)};
  // Paths in the file are relative to its directory (common/paths.hpp).
  auto path_in_file = [&base_dir](std::string& path) { path = common::resolve_path(base_dir, path); };
  auto parsed = common::parse_toml(toml_text, origin);
  if (!parsed) return std::move(parsed).error();
  const toml::table& root = *parsed;
  Config c;
  c.source = std::string(source);

  const TomlTable top(root, origin, "");
  COMMON_TRY(top.only(
      {"server", "foxglove", "mqtt", "ros2", "auth", "control", "safety", "learning", "teaching", "odometry", "model", "hal", "store", "log",
       "power", "camera"}));
  {
    OBMS_SECTION(t, top, "server");
    COMMON_TRY(t.only({"listen", "max_line_bytes", "send_queue_telemetry", "send_queue_hard_max", "handshake_timeout_s",
                     "max_clients", "allow_takeover", "monitor_may_estop", "send_buffer_bytes",
                     "max_requests_in_flight", "max_unauthenticated", "max_unauthenticated_per_address",
                     "handshake_timeout_busy_s"}));
    std::string listen;
    COMMON_TRY(t.get("listen", listen));
    // apply_listen() also serves --listen, so its message names no file;
    // from a file the error must say which file and key (found by fuzz_config).
    if (!listen.empty()) {
      if (auto r = apply_listen(c, listen); !r) return bad(source, "server.listen", r.error().message);
    }
    COMMON_TRY(t.get("max_line_bytes", c.server.max_line_bytes));
    COMMON_TRY(t.get("send_queue_telemetry", c.server.send_queue_telemetry));
    COMMON_TRY(t.get("send_queue_hard_max", c.server.send_queue_hard_max));
    COMMON_TRY(t.get("max_requests_in_flight", c.server.max_requests_in_flight));
    COMMON_TRY(t.get("handshake_timeout_s", c.server.handshake_timeout_s));
    COMMON_TRY(t.get("max_clients", c.server.max_clients));
    COMMON_TRY(t.get("max_unauthenticated", c.server.max_unauthenticated));
    COMMON_TRY(t.get("max_unauthenticated_per_address", c.server.max_unauthenticated_per_address));
    COMMON_TRY(t.get("handshake_timeout_busy_s", c.server.handshake_timeout_busy_s));
    COMMON_TRY(t.get("allow_takeover", c.server.allow_takeover));
    COMMON_TRY(t.get("monitor_may_estop", c.server.monitor_may_estop));
    COMMON_TRY(t.get("send_buffer_bytes", c.server.send_buffer_bytes));
  }
  {
    OBMS_SECTION(t, top, "foxglove");
    COMMON_TRY(t.only({"enabled", "listen", "rate_hz", "queue_messages", "max_clients", "max_message_bytes",
                       "send_buffer_bytes", "max_subscriptions", "max_subscriptions_per_op", "tick_messages_per_client",
                       "tick_bytes_per_client", "tick_budget_ms", "idle_timeout_s"}));
    COMMON_TRY(t.get("enabled", c.foxglove.enabled));
    COMMON_TRY(get_address(t, "listen", source, "foxglove.listen", c.foxglove.listen_host, c.foxglove.listen_port));
    COMMON_TRY(t.get("rate_hz", c.foxglove.rate_hz));
    COMMON_TRY(t.get("queue_messages", c.foxglove.queue_messages));
    COMMON_TRY(t.get("max_clients", c.foxglove.max_clients));
    COMMON_TRY(t.get("max_message_bytes", c.foxglove.max_message_bytes));
    COMMON_TRY(t.get("send_buffer_bytes", c.foxglove.send_buffer_bytes));
    COMMON_TRY(t.get("max_subscriptions", c.foxglove.max_subscriptions));
    COMMON_TRY(t.get("max_subscriptions_per_op", c.foxglove.max_subscriptions_per_op));
    COMMON_TRY(t.get("tick_messages_per_client", c.foxglove.tick_messages_per_client));
    COMMON_TRY(t.get("tick_bytes_per_client", c.foxglove.tick_bytes_per_client));
    COMMON_TRY(t.get("tick_budget_ms", c.foxglove.tick_budget_ms));
    COMMON_TRY(t.get("idle_timeout_s", c.foxglove.idle_timeout_s));
  }
  {
    OBMS_SECTION(t, top, "ros2");
    COMMON_TRY(t.only({"enabled", "domain_id", "interfaces", "cmd_vel", "allow_takeover"}));
    COMMON_TRY(t.get("enabled", c.ros2.enabled));
    COMMON_TRY(t.get("cmd_vel", c.ros2.cmd_vel));
    COMMON_TRY(t.get("allow_takeover", c.ros2.allow_takeover));
    // A key that would silently do nothing is refused.
    if (c.ros2.cmd_vel && !c.ros2.enabled) return t.error("cmd_vel", "needs enabled = true (the DDS participant)");
    if (c.ros2.allow_takeover && !c.ros2.cmd_vel) return t.error("allow_takeover", "needs cmd_vel = true");
    if (c.ros2.allow_takeover && !c.server.allow_takeover) {
      return t.error("allow_takeover", "needs [server] allow_takeover = true (no client may take the lease)");
    }
    std::int64_t domain = c.ros2.domain_id;
    COMMON_TRY(t.get("domain_id", domain));
    if (domain < 0 || domain > 232) {
      return t.error("domain_id", "expected a DDS domain id in 0..232, got " + std::to_string(domain));
    }
    c.ros2.domain_id = static_cast<int>(domain);
    COMMON_TRY(parse_ros2_interfaces(t, c.ros2.interfaces));
  }
  {
    OBMS_SECTION(t, top, "mqtt");
    COMMON_TRY(t.only({"enabled", "broker", "name", "topic_prefix", "telemetry_rate_hz", "status_interval_s",
                       "keepalive_s", "reconnect_min_s", "reconnect_max_s", "event_queue", "tls_ca_file",
                       "tls_cert_file", "tls_key_file", "username", "password_file"}));
    COMMON_TRY(t.get("enabled", c.mqtt.enabled));
    COMMON_TRY(get_address(t, "broker", source, "mqtt.broker", c.mqtt.broker_host, c.mqtt.broker_port));
    COMMON_TRY(t.get("name", c.mqtt.name));
    COMMON_TRY(t.get("topic_prefix", c.mqtt.topic_prefix));
    COMMON_TRY(t.get("telemetry_rate_hz", c.mqtt.telemetry_rate_hz));
    COMMON_TRY(t.get("status_interval_s", c.mqtt.status_interval_s));
    COMMON_TRY(t.get("keepalive_s", c.mqtt.keepalive_s));
    COMMON_TRY(t.get("reconnect_min_s", c.mqtt.reconnect_min_s));
    COMMON_TRY(t.get("reconnect_max_s", c.mqtt.reconnect_max_s));
    COMMON_TRY(t.get("event_queue", c.mqtt.event_queue));
    COMMON_TRY(t.get("tls_ca_file", c.mqtt.tls_ca_file));
    COMMON_TRY(t.get("tls_cert_file", c.mqtt.tls_cert_file));
    COMMON_TRY(t.get("tls_key_file", c.mqtt.tls_key_file));
    path_in_file(c.mqtt.tls_ca_file);
    path_in_file(c.mqtt.tls_cert_file);
    path_in_file(c.mqtt.tls_key_file);
    if (!c.mqtt.tls_key_file.empty()) {
      if (auto r = common::check_private_file(c.mqtt.tls_key_file, "mqtt.tls_key_file", "bad_config"); !r) {
        return common::fail("bad_config", std::string(source) + ": " + r.error().message);
      }
    }
    COMMON_TRY(t.get("username", c.mqtt.username));
    std::string password_file;
    COMMON_TRY(t.get("password_file", password_file));
    path_in_file(password_file);
    if (!password_file.empty()) {
      auto p = common::read_private_file(password_file, "mqtt.password_file", "bad_config");
      if (!p) return common::fail("bad_config", std::string(source) + ": " + p.error().message);
      c.mqtt.password = *p;
    }
  }
  {
    OBMS_SECTION(t, top, "auth");
    COMMON_TRY(t.only({"control_token", "monitor_token", "control_token_file", "monitor_token_file"}));
    std::string control_file;
    std::string monitor_file;
    COMMON_TRY(t.get("control_token", c.auth.control_token));
    COMMON_TRY(t.get("monitor_token", c.auth.monitor_token));
    COMMON_TRY(t.get("control_token_file", control_file));
    COMMON_TRY(t.get("monitor_token_file", monitor_file));
    path_in_file(control_file);
    path_in_file(monitor_file);
    std::optional<common::Error> e;
    if (!control_file.empty()) c.auth.control_token = read_token_file(control_file, source, "auth.control_token_file", e);
    if (e) return *e;
    if (!monitor_file.empty()) c.auth.monitor_token = read_token_file(monitor_file, source, "auth.monitor_token_file", e);
    if (e) return *e;
  }
  {
    OBMS_SECTION(t, top, "control");
    COMMON_TRY(t.only({"rate_hz", "clock", "lockstep_free_run", "watchdog_s", "max_command_age_s",
                       "holder_silence_timeout_s", "realtime_priority", "io_realtime_priority", "lock_memory",
                       "cpu_affinity"}));
    std::string clock;
    std::string free_run;
    COMMON_TRY(t.get("rate_hz", c.control.rate_hz));
    COMMON_TRY(t.get("clock", clock));
    COMMON_TRY(t.get("lockstep_free_run", free_run));
    COMMON_TRY(t.get("watchdog_s", c.control.watchdog_s));
    COMMON_TRY(t.get("max_command_age_s", c.control.max_command_age_s));
    COMMON_TRY(t.get("holder_silence_timeout_s", c.control.holder_silence_timeout_s));
    COMMON_TRY(t.get("realtime_priority", c.control.realtime_priority, 0, ControlConfig::kMaxRealtimePriority));
    COMMON_TRY(t.get("io_realtime_priority", c.control.io_realtime_priority, 0, ControlConfig::kMaxRealtimePriority));
    if (c.control.io_realtime_priority > 0 && c.control.realtime_priority > 0 &&
        c.control.io_realtime_priority >= c.control.realtime_priority) {
      return t.error("io_realtime_priority",
                     "must be below realtime_priority (" + std::to_string(c.control.realtime_priority) + "), got " +
                         std::to_string(c.control.io_realtime_priority) +
                         ": the io thread must never preempt the control thread's tick");
    }
    COMMON_TRY(t.get("lock_memory", c.control.lock_memory));
    COMMON_TRY(parse_cpu_affinity(t, c.control.cpu_affinity));
    if (clock == "real") c.control.clock = ClockKind::real;
    else if (clock == "lockstep") c.control.clock = ClockKind::lockstep;
    else if (!clock.empty()) return t.error("clock", "must be \"real\" or \"lockstep\", got \"" + clock + "\"");
    if (free_run == "realtime") c.control.lockstep_free_run = FreeRun::realtime;
    else if (free_run == "fast") c.control.lockstep_free_run = FreeRun::fast;
    else if (free_run == "pause") c.control.lockstep_free_run = FreeRun::pause;
    else if (!free_run.empty()) return t.error("lockstep_free_run", "must be realtime, fast or pause, got \"" + free_run + "\"");
  }
  {
    OBMS_SECTION(t, top, "safety");
    COMMON_TRY(t.only({"deadman_s", "neutral_rad_s", "limits_enabled", "max_wheel_speed_rad_s", "max_wheel_accel_rad_s2"}));
    COMMON_TRY(t.get("deadman_s", c.safety.deadman_s));
    COMMON_TRY(t.get("neutral_rad_s", c.safety.neutral_rad_s));
    COMMON_TRY(t.get("limits_enabled", c.safety.limits_enabled));
    COMMON_TRY(t.get("max_wheel_speed_rad_s", c.safety.max_wheel_speed_rad_s));
    COMMON_TRY(t.get("max_wheel_accel_rad_s2", c.safety.max_wheel_accel_rad_s2));
  }
  {
    OBMS_SECTION(t, top, "learning");
    COMMON_TRY(t.only({"on_at_start", "inputs", "compass_encoding", "compass_reference", "reserve_units", "mirror", "sonar_horizon_m", "progress_m", "target", "stop_output", "stop_threshold", "stop_neutral_rad_s", "stop_neighbours", "kernel", "ran"}));
    std::string inputs;
    std::string compass;
    std::string reference;
    COMMON_TRY(t.get("on_at_start", c.learning.on_at_start));
    COMMON_TRY(t.get("inputs", inputs));
    COMMON_TRY(t.get("compass_encoding", compass));
    COMMON_TRY(t.get("compass_reference", reference));
    COMMON_TRY(t.get("reserve_units", c.learning.reserve_units));
    COMMON_TRY(t.get("mirror", c.learning.mirror));
    COMMON_TRY(t.get("sonar_horizon_m", c.learning.sonar_horizon_m));
    if (!(c.learning.sonar_horizon_m == 0.0 || (c.learning.sonar_horizon_m > 0.0 && c.learning.sonar_horizon_m <= 100.0)))
      return t.error("sonar_horizon_m", "must be 0 (the sonars' max range) or in (0, 100] m");
    COMMON_TRY(t.get("progress_m", c.learning.progress_m));
    COMMON_TRY(t.get("stop_output", c.learning.stop_output));
    COMMON_TRY(t.get("stop_threshold", c.learning.stop_threshold));
    if (!(c.learning.stop_threshold > 0.0 && c.learning.stop_threshold < 1.0))
      return t.error("stop_threshold", "must be in (0, 1) (the stop output is trained as 0 driving, 1 held still)");
    COMMON_TRY(t.get("stop_neutral_rad_s", c.learning.stop_neutral_rad_s));
    if (!(c.learning.stop_neutral_rad_s >= 0.0 && c.learning.stop_neutral_rad_s <= 10.0))
      return t.error("stop_neutral_rad_s", "must be in [0, 10] rad/s");
    COMMON_TRY(t.get("stop_neighbours", c.learning.stop_neighbours));
    if (c.learning.stop_neighbours > kMaxStopNeighbours)
      return t.error("stop_neighbours", "must be in [0, " + std::to_string(kMaxStopNeighbours) + "] (0 = the network's stop output)");
    std::string target;
    COMMON_TRY(t.get("target", target));
    if (target == "limited") c.learning.target_limited = true;
    else if (target == "command") c.learning.target_limited = false;
    else if (!target.empty()) return t.error("target", "must be \"limited\" or \"command\", got \"" + target + "\"");
    std::string kernel;
    COMMON_TRY(t.get("kernel", kernel));
    if (kernel == "scalar") c.learning.kernel = learn::Kernel::scalar;
    else if (kernel == "vectorised") c.learning.kernel = learn::Kernel::vectorised;
    else if (kernel == "auto") c.learning.kernel.reset();
    else if (!kernel.empty())
      return t.error("kernel", "must be \"auto\", \"scalar\" or \"vectorised\", got \"" + kernel + "\"");
    if (!(c.learning.progress_m == 0.0 || (c.learning.progress_m > 0.0 && c.learning.progress_m <= 10000.0)))
      return t.error("progress_m", "must be 0 (no progress input) or in (0, 10000] m");
    OBMS_SECTION(ran, t, "ran");
    if (inputs == "sonar") c.learning.compass = false;
    else if (inputs == "sonar+compass") c.learning.compass = true;
    else if (!inputs.empty()) return t.error("inputs", "must be \"sonar\" or \"sonar+compass\", got \"" + inputs + "\"");
    if (compass == "raw") c.learning.compass_sincos = false;
    else if (compass == "sincos") c.learning.compass_sincos = true;
    else if (!compass.empty()) return t.error("compass_encoding", "must be \"raw\" or \"sincos\", got \"" + compass + "\"");
    if (reference == "world") c.learning.compass_from_start = false;
    else if (reference == "start") c.learning.compass_from_start = true;
    else if (!reference.empty())
      return t.error("compass_reference", "must be \"world\" or \"start\", got \"" + reference + "\"");
    if (c.learning.compass_from_start && !c.learning.compass)
      return t.error("compass_reference", "\"start\" measures the compass input, but inputs is \"sonar\" (set inputs = "
                                          "\"sonar+compass\")");
    // The preset first (whatever its place in the table), then single values.
    // The other keys are learn::RanParams's own: set() refuses unknown ones.
    if (ran.contains("preset")) {
      std::string preset;
      COMMON_TRY(ran.get("preset", preset));
      auto p = learn::RanParams::preset(preset);
      if (!p) return ran.error("preset", p.error().message);
      c.learning.preset = preset;
      c.learning.ran = *p;
    }
    if (ran.raw() != nullptr) {
      for (const auto& [k, v] : *ran.raw()) {
        const std::string key(k.str());
        if (key == "preset") continue;
        common::Result<void> r;
        if (v.is_number()) r = c.learning.ran.set(key, *v.value<double>());
        else if (v.is_boolean()) r = c.learning.ran.set(key, std::string_view(*v.value<bool>() ? "true" : "false"));
        else if (v.is_string()) r = c.learning.ran.set(key, std::string_view(*v.value<std::string>()));
        else return ran.error(key, "must be a number, bool or string");
        if (!r) return ran.error(key, r.error().message);
      }
    }
    if (auto r = c.learning.ran.validate(); !r) return bad(source, "learning.ran", r.error().message);
  }
  {
    OBMS_SECTION(t, top, "teaching");
    COMMON_TRY(parse_teaching(t, c.teaching));
  }
  {
    OBMS_SECTION(t, top, "odometry");
    COMMON_TRY(t.only({"fuse_compass", "compass_time_constant_s"}));
    COMMON_TRY(t.get("fuse_compass", c.odometry.fuse_compass));
    // Above 0 (a gain of 1 would make the heading the raw compass); an hour
    // is already "encoders alone" for any drive.
    COMMON_TRY(t.get("compass_time_constant_s", c.odometry.compass_time_constant_s,
                     common::NumberRange::above_up_to(0.0, 3600.0)));
  }
  {
    OBMS_SECTION(t, top, "model");
    COMMON_TRY(t.only({"dir", "load_at_start"}));
    COMMON_TRY(t.get("dir", c.model.dir));
    path_in_file(c.model.dir);
    COMMON_TRY(t.get("load_at_start", c.model.load_at_start));
  }
  {
    OBMS_SECTION(t, top, "hal");
    COMMON_TRY(t.only({"backend", "world", "seed", "start", "robot", "sim", "boards"}));
    COMMON_TRY(t.get("backend", c.hal.backend));
    COMMON_TRY(t.get("world", c.hal.world));
    path_in_file(c.hal.world);
    COMMON_TRY(t.get("seed", c.hal.seed));
    COMMON_TRY(t.get("start", c.hal.start));
    OBMS_SECTION(robot, t, "robot");
    OBMS_SECTION(sim_table, t, "sim");
    OBMS_SECTION(boards, t, "boards");
    if (robot.raw() != nullptr) c.hal.robot = *robot.raw();
    if (sim_table.raw() != nullptr) c.hal.sim = *sim_table.raw();
    if (boards.raw() != nullptr) c.hal.boards = *boards.raw();
    // A board's device node written relative (a pty link made by board-emu
    // --link next to the file) is relative to the file too, and so is an I2C
    // bus given as a path (not the keyword "scm"). Only strings are
    // rewritten; check_board_config reports anything else.
    for (auto&& [name, board] : c.hal.boards) {
      auto* table = board.as_table();
      if (table == nullptr) continue;
      if (auto* device = table->get_as<std::string>("device")) path_in_file(device->get());
      if (auto* bus = table->get_as<std::string>("bus"); bus != nullptr && bus->get().find('/') != std::string::npos) {
        path_in_file(bus->get());
      }
    }
    // obms keeps the run's world, seed and start in [hal] (the flags
    // override them there); a second place for them would be ambiguous.
    for (const char* key : {"world", "seed", "start"}) {
      if (sim_table.contains(key)) {
        return sim_table.error(key, std::string("set it as hal.") + key + " (in [hal], not [hal.sim])");
      }
    }
    auto description = hal::config::parse_robot(c.hal.robot, source, "hal.robot");
    if (!description) return std::move(description).error();
    c.hal.description = std::move(*description);
    auto sim_settings = hal::config::parse_sim(c.hal.sim, source, c.hal.description, "hal.sim");
    if (!sim_settings) return std::move(sim_settings).error();
    c.hal.sim_options = sim_settings->options;
    // The board tables are checked here, whatever the backend, so a typo
    // under [hal.boards.*] stops start-up naming the file (issue 12);
    // devices are opened only by the serial backend's configure().
    if (!c.hal.boards.empty()) {
      COMMON_TRY(hal::check_board_config(c.hal.boards, c.hal.description, source, "hal.boards"));
    }
  }
  {
    OBMS_SECTION(t, top, "power");
    COMMON_TRY(t.only({"enabled", "required", "warning_fraction", "critical_fraction", "hysteresis_fraction",
                       "critical_max_wheel_speed_rad_s", "average_window_s", "min_voltage_v", "max_voltage_v",
                       "max_abs_current_a"}));
    COMMON_TRY(t.get("enabled", c.power.enabled));
    COMMON_TRY(t.get("required", c.power.required));
    COMMON_TRY(t.get("warning_fraction", c.power.warning_fraction));
    COMMON_TRY(t.get("critical_fraction", c.power.critical_fraction));
    COMMON_TRY(t.get("hysteresis_fraction", c.power.hysteresis_fraction));
    COMMON_TRY(t.get("critical_max_wheel_speed_rad_s", c.power.critical_max_wheel_speed_rad_s));
    COMMON_TRY(t.get("average_window_s", c.power.average_window_s));
    COMMON_TRY(t.get("min_voltage_v", c.power.min_voltage_v));
    COMMON_TRY(t.get("max_voltage_v", c.power.max_voltage_v));
    COMMON_TRY(t.get("max_abs_current_a", c.power.max_abs_current_a));
  }
  {
    OBMS_SECTION(t, top, "camera");
    COMMON_TRY(t.only({"enabled", "backend", "device", "width", "height", "rate_hz", "jpeg_quality", "record_rate_hz",
                       "record_budget_mb", "mount_x_m", "mount_y_m", "mount_z_m", "mount_yaw_deg", "mount_pitch_deg"}));
    COMMON_TRY(t.get("enabled", c.camera.enabled));
    COMMON_TRY(t.get("backend", c.camera.backend));
    COMMON_TRY(t.get("device", c.camera.device));
    COMMON_TRY(t.get("width", c.camera.width, 16, 4096));
    COMMON_TRY(t.get("height", c.camera.height, 16, 4096));
    COMMON_TRY(t.get("rate_hz", c.camera.rate_hz));
    COMMON_TRY(t.get("jpeg_quality", c.camera.jpeg_quality, 1, 100));
    COMMON_TRY(t.get("record_rate_hz", c.camera.record_rate_hz));
    COMMON_TRY(t.get("record_budget_mb", c.camera.record_budget_mb));
    COMMON_TRY(t.get("mount_x_m", c.camera.mount_x_m));
    COMMON_TRY(t.get("mount_y_m", c.camera.mount_y_m));
    COMMON_TRY(t.get("mount_z_m", c.camera.mount_z_m));
    COMMON_TRY(t.get("mount_yaw_deg", c.camera.mount_yaw_deg));
    COMMON_TRY(t.get("mount_pitch_deg", c.camera.mount_pitch_deg));
  }
  {
    OBMS_SECTION(t, top, "store");
    COMMON_TRY(t.only({"db", "auto_session", "max_page_count", "retry_attempts", "retry_initial_backoff_ms",
                       "retry_max_backoff_ms"}));
    COMMON_TRY(t.get("db", c.store.db));
    path_in_file(c.store.db);
    COMMON_TRY(t.get("auto_session", c.store.auto_session));
    COMMON_TRY(t.get("max_page_count", c.store.max_page_count, 0));
    // Bounded so a typo cannot stall the writer for hours behind a lock.
    COMMON_TRY(t.get("retry_attempts", c.store.retry_attempts, 0, 20));
    COMMON_TRY(t.get("retry_initial_backoff_ms", c.store.retry_initial_backoff_ms, 1, 60000));
    COMMON_TRY(t.get("retry_max_backoff_ms", c.store.retry_max_backoff_ms, 1, 60000));
    if (c.store.retry_max_backoff_ms < c.store.retry_initial_backoff_ms) {
      return t.error("retry_max_backoff_ms", std::to_string(c.store.retry_max_backoff_ms) +
                                                 ": must be at least retry_initial_backoff_ms (" +
                                                 std::to_string(c.store.retry_initial_backoff_ms) + ")");
    }
  }
  {
    OBMS_SECTION(t, top, "log");
    COMMON_TRY(t.only({"level"}));
    COMMON_TRY(t.get("level", c.log_level));
    if (!common::is_log_level(c.log_level)) {
      return t.error("level", "'" + c.log_level + "' is not one of " + std::string(common::kLogLevelNames));
    }
  }
  return c;
}

common::Result<Config> load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) return common::fail("io", "cannot read config file " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path, common::config_dir(path));
}

common::Result<std::pair<std::string, std::uint16_t>> split_host_port(std::string_view host_port) {
  const std::string text(host_port);
  std::string host;
  std::string port;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':') {
      return common::fail("bad_config", "listen address '" + text + "': expected [IPV6]:PORT");
    }
    host = text.substr(1, close - 1);
    port = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos) return common::fail("bad_config", "listen address '" + text + "': expected HOST:PORT");
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  if (host.empty()) return common::fail("bad_config", "listen address '" + text + "': empty host");
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || p < 0 || p > 65535) {
    return common::fail("bad_config", "listen address '" + text + "': port must be 0..65535");
  }
  return std::pair{host, static_cast<std::uint16_t>(p)};
}

namespace {

common::Result<void> assign_address(std::string_view host_port, std::string& host, std::uint16_t& port) {
  auto hp = split_host_port(host_port);
  if (!hp) return hp.error();
  host = hp->first;
  port = hp->second;
  return {};
}

}  // namespace

common::Result<void> apply_listen(Config& config, std::string_view host_port) {
  return assign_address(host_port, config.server.listen_host, config.server.listen_port);
}

common::Result<void> apply_mqtt_broker(Config& config, std::string_view host_port) {
  COMMON_TRY(assign_address(host_port, config.mqtt.broker_host, config.mqtt.broker_port));
  config.mqtt.enabled = true;
  return {};
}

common::Result<void> apply_foxglove_listen(Config& config, std::string_view host_port) {
  COMMON_TRY(assign_address(host_port, config.foxglove.listen_host, config.foxglove.listen_port));
  config.foxglove.enabled = true;
  return {};
}

common::Result<void> check_teaching(const TeachingConfig& t) {
  const auto num = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf);
  };
  const std::string range = "[0, " + num(TeachingConfig::kMaxFraction) + "]";
  if (!(t.perturb_turn >= 0.0 && t.perturb_turn <= TeachingConfig::kMaxFraction)) {
    return common::fail("bad_config", "perturb_turn: must be in " + range +
                                          " (a fraction of the maximum wheel speed), got " + num(t.perturb_turn));
  }
  if (!(t.perturb_tau_s > 0.0 && t.perturb_tau_s <= TeachingConfig::kMaxTauS)) {
    return common::fail("bad_config", "perturb_tau_s: must be > 0 and at most " + num(TeachingConfig::kMaxTauS) +
                                          " s, got " + num(t.perturb_tau_s));
  }
  if (t.perturb_max && !(*t.perturb_max >= 0.0 && *t.perturb_max <= TeachingConfig::kMaxFraction)) {
    return common::fail("bad_config", "perturb_max: must be in " + range +
                                          " (a fraction of the maximum wheel speed), got " + num(*t.perturb_max));
  }
  if (t.perturb_seed > (std::uint64_t{1} << 53) - 1) {  // status and events carry it as a JSON integer
    return common::fail("bad_config", "perturb_seed: must be in [0, 2^53-1], got " + std::to_string(t.perturb_seed));
  }
  return {};
}

common::Result<void> validate(const Config& c) {
  const auto& s = c.source;
  if (!(c.control.rate_hz >= 1.0 && c.control.rate_hz <= 1000.0)) return bad(s, "control.rate_hz", "must be in [1, 1000]");
  if (!(c.safety.deadman_s > 0.0 && c.safety.deadman_s <= 10.0)) return bad(s, "safety.deadman_s", "must be in (0, 10]");
  if (c.safety.deadman_s < 1.0 / c.control.rate_hz) {
    return bad(s, "safety.deadman_s", "must be at least one control period");
  }
  if (!(c.safety.neutral_rad_s > 0.0)) return bad(s, "safety.neutral_rad_s", "must be > 0");
  if (!(c.safety.max_wheel_speed_rad_s > 0.0)) return bad(s, "safety.max_wheel_speed_rad_s", "must be > 0");
  if (!(c.safety.max_wheel_accel_rad_s2 > 0.0)) return bad(s, "safety.max_wheel_accel_rad_s2", "must be > 0");
  {
    const auto& p = c.power;
    if (!(p.critical_fraction >= 0.0 && p.critical_fraction < 1.0))
      return bad(s, "power.critical_fraction", "must be in [0, 1)");
    if (!(p.warning_fraction >= p.critical_fraction && p.warning_fraction <= 1.0))
      return bad(s, "power.warning_fraction", "must be in [critical_fraction, 1]");
    if (!(p.hysteresis_fraction >= 0.0 && p.hysteresis_fraction <= 0.2))
      return bad(s, "power.hysteresis_fraction", "must be in [0, 0.2]");
    if (!(p.critical_max_wheel_speed_rad_s > 0.0 && std::isfinite(p.critical_max_wheel_speed_rad_s)))
      return bad(s, "power.critical_max_wheel_speed_rad_s", "must be > 0");
    if (!(p.average_window_s >= 10.0 && p.average_window_s <= PowerConfig::kMaxWindowS))
      return bad(s, "power.average_window_s", "must be in [10, 600]");
    if (!(p.min_voltage_v >= 0.0 && p.max_voltage_v > p.min_voltage_v && std::isfinite(p.max_voltage_v)))
      return bad(s, "power.max_voltage_v", "must be finite and above min_voltage_v (>= 0)");
    if (!(p.max_abs_current_a > 0.0 && std::isfinite(p.max_abs_current_a)))
      return bad(s, "power.max_abs_current_a", "must be > 0");
  }
  if (c.camera.backend != "sim" && c.camera.backend != "v4l2" && c.camera.backend != "none")
    return bad(s, "camera.backend", "must be sim, v4l2 or none, not '" + c.camera.backend + "'");
  if (!(std::isfinite(c.camera.rate_hz) && c.camera.rate_hz > 0.0 && c.camera.rate_hz <= 60.0))
    return bad(s, "camera.rate_hz", "must be in (0, 60]");
  if (!(std::isfinite(c.camera.record_rate_hz) && c.camera.record_rate_hz >= 0.0 &&
        c.camera.record_rate_hz <= c.camera.rate_hz))
    return bad(s, "camera.record_rate_hz", "must be in [0, camera.rate_hz] (0 = record no frames)");
  if (!(std::isfinite(c.camera.record_budget_mb) && c.camera.record_budget_mb >= 0.0 && c.camera.record_budget_mb <= 1e7))
    return bad(s, "camera.record_budget_mb", "must be in [0, 1e7] (0 = no limit)");
  for (const auto& [key, v, lim] : {std::tuple{"camera.mount_x_m", c.camera.mount_x_m, 10.0},
                                    std::tuple{"camera.mount_y_m", c.camera.mount_y_m, 10.0},
                                    std::tuple{"camera.mount_z_m", c.camera.mount_z_m, 10.0},
                                    std::tuple{"camera.mount_yaw_deg", c.camera.mount_yaw_deg, 180.0},
                                    std::tuple{"camera.mount_pitch_deg", c.camera.mount_pitch_deg, 90.0}}) {
    if (!(std::isfinite(v) && std::abs(v) <= lim))
      return bad(s, key, "must be within +/-" + std::to_string(static_cast<int>(lim)));
  }
  if (!(std::isfinite(c.foxglove.rate_hz) && c.foxglove.rate_hz >= 0.0 && c.foxglove.rate_hz <= 1000.0))
    return bad(s, "foxglove.rate_hz", "must be in [0, 1000] (0 = every tick)");
  if (c.foxglove.queue_messages < 1 || c.foxglove.queue_messages > 65536)
    return bad(s, "foxglove.queue_messages", "must be in [1, 65536]");
  if (c.foxglove.max_clients < 1 || c.foxglove.max_clients > 4096)
    return bad(s, "foxglove.max_clients", "must be in [1, 4096]");
  if (c.foxglove.max_message_bytes < 1024 || c.foxglove.max_message_bytes > (16u << 20))
    return bad(s, "foxglove.max_message_bytes", "must be in [1024, 16777216]");
  if (c.foxglove.max_subscriptions < 1 || c.foxglove.max_subscriptions > 65536)
    return bad(s, "foxglove.max_subscriptions", "must be in [1, 65536]");
  if (c.foxglove.max_subscriptions_per_op < 1 || c.foxglove.max_subscriptions_per_op > 65536)
    return bad(s, "foxglove.max_subscriptions_per_op", "must be in [1, 65536]");
  if (c.foxglove.tick_messages_per_client < 1 || c.foxglove.tick_messages_per_client > 65536)
    return bad(s, "foxglove.tick_messages_per_client", "must be in [1, 65536]");
  if (c.foxglove.tick_bytes_per_client < 4096 || c.foxglove.tick_bytes_per_client > (64u << 20))
    return bad(s, "foxglove.tick_bytes_per_client", "must be in [4096, 67108864]");
  if (!(std::isfinite(c.foxglove.tick_budget_ms) && c.foxglove.tick_budget_ms >= 0.1 && c.foxglove.tick_budget_ms <= 1000.0))
    return bad(s, "foxglove.tick_budget_ms", "must be in [0.1, 1000] ms");
  if (!(std::isfinite(c.foxglove.idle_timeout_s) && c.foxglove.idle_timeout_s >= 0.5 && c.foxglove.idle_timeout_s <= 3600.0))
    return bad(s, "foxglove.idle_timeout_s", "must be in [0.5, 3600] s");
  {
    const auto& m = c.mqtt;
    auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
    if (!in(m.telemetry_rate_hz, 0.0, 100.0)) return bad(s, "mqtt.telemetry_rate_hz", "must be in [0, 100] (0 = none)");
    if (!in(m.status_interval_s, 0.1, 3600.0)) return bad(s, "mqtt.status_interval_s", "must be in [0.1, 3600] s");
    if (!in(m.keepalive_s, 5.0, 3600.0)) return bad(s, "mqtt.keepalive_s", "must be in [5, 3600] s (libmosquitto's least)");
    if (!in(m.reconnect_min_s, 0.05, 3600.0) || !in(m.reconnect_max_s, m.reconnect_min_s, 3600.0))
      return bad(s, "mqtt.reconnect_min_s", "reconnect delays must satisfy 0.05 <= min <= max <= 3600 s");
    if (m.event_queue < 1 || m.event_queue > 1000000) return bad(s, "mqtt.event_queue", "must be in [1, 1000000]");
    // Topic levels, the client id and the user name go to the broker as
    // MQTT UTF-8 strings, which may hold no control character.
    for (const auto& [key, text] : {std::pair<const char*, const std::string*>{"mqtt.name", &m.name},
                                    {"mqtt.topic_prefix", &m.topic_prefix},
                                    {"mqtt.username", &m.username}}) {
      if (const std::string problem = mqtt_text_problem(*text); !problem.empty()) return bad(s, key, problem);
    }
    if (m.topic_prefix.empty() || m.topic_prefix.find_first_of("+#") != std::string::npos)
      return bad(s, "mqtt.topic_prefix", "must be non-empty, without MQTT wildcards + or #");
    if (m.name.find_first_of("/+#") != std::string::npos)
      return bad(s, "mqtt.name", "must not contain '/', '+' or '#' (it is one topic level)");
    if (m.tls_cert_file.empty() != m.tls_key_file.empty())
      return bad(s, "mqtt.tls_cert_file", "a client certificate needs both tls_cert_file and tls_key_file");
    if (!m.tls_cert_file.empty() && m.tls_ca_file.empty())
      return bad(s, "mqtt.tls_ca_file", "a client certificate needs TLS: set tls_ca_file");
  }
  if (c.foxglove.send_buffer_bytes > (64u << 20))
    return bad(s, "foxglove.send_buffer_bytes", "must be in [0, 67108864] (0 = kernel default)");
  if (c.server.max_line_bytes < 1024 || c.server.max_line_bytes > (16u << 20)) {
    return bad(s, "server.max_line_bytes", "must be in [1024, 16777216]");
  }
  if (c.server.send_queue_telemetry < 1) return bad(s, "server.send_queue_telemetry", "must be >= 1");
  if (c.server.send_queue_hard_max < 16) return bad(s, "server.send_queue_hard_max", "must be >= 16");
  // Below the hard bound, so that a client's own replies alone can never
  // overflow its queue: only events sent to a client that does not read can.
  if (c.server.max_requests_in_flight < 1 || c.server.max_requests_in_flight >= c.server.send_queue_hard_max) {
    return bad(s, "server.max_requests_in_flight", "must be >= 1 and less than server.send_queue_hard_max");
  }
  if (!(c.server.handshake_timeout_s > 0.0)) return bad(s, "server.handshake_timeout_s", "must be > 0");
  if (c.server.max_clients < 1) return bad(s, "server.max_clients", "must be >= 1");
  if (c.server.max_unauthenticated < 1) return bad(s, "server.max_unauthenticated", "must be >= 1");
  if (c.server.max_unauthenticated_per_address < 1) {
    return bad(s, "server.max_unauthenticated_per_address", "must be >= 1");
  }
  if (!(c.server.handshake_timeout_busy_s > 0.0)) return bad(s, "server.handshake_timeout_busy_s", "must be > 0");
  if (c.server.send_buffer_bytes != 0 && (c.server.send_buffer_bytes < 1024 || c.server.send_buffer_bytes > (64u << 20))) {
    return bad(s, "server.send_buffer_bytes", "must be 0 (kernel default) or in [1024, 67108864]");
  }
  if (c.control.clock == ClockKind::lockstep && c.hal.backend != "sim" && c.hal.backend != "fake") {
    return bad(s, "control.clock", "lockstep needs a simulated backend (hal.backend = \"sim\"), not \"" + c.hal.backend +
                                       "\": real boards run on the real clock");
  }
  if (!(c.control.max_command_age_s >= 0.0 && c.control.max_command_age_s <= 10.0)) {
    return bad(s, "control.max_command_age_s", "must be in [0, 10] (0 = off)");
  }
  const double silence_s = c.control.holder_silence_timeout_s;
  // Below 0.5 s a client's heartbeat (a third of it) would flood the link.
  if (!(silence_s == 0.0 || (silence_s >= 0.5 && silence_s <= 3600.0))) {
    return bad(s, "control.holder_silence_timeout_s", "must be 0 (off) or in [0.5, 3600]");
  }
  if (c.model.dir.empty()) return bad(s, "model.dir", "must not be empty");
  return {};
}

}  // namespace obms
