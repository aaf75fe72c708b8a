#include "rcss/config.hpp"

#include <sys/stat.h>

#include "common/paths.hpp"
#include "common/private_file.hpp"
#include "common/toml_reader.hpp"
#include "rcss/teach_buttons.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

namespace rcss {
namespace {

using common::fail;

using common::NumberRange;
using common::TomlTable;


// rcss's errors carry code "config" (exit code "usage", rcss/exit_codes.cpp).
common::TomlOrigin origin_of(const std::string& file) { return {file, "config"}; }

common::Result<void> read_root(const toml::table& root, const std::string& origin, RcssConfig& c) {
  const TomlTable top(root, origin_of(origin), "");
  COMMON_TRY(top.only({"connect", "token_file", "monitor_token_file", "role", "resend_hz", "joystick", "teleop", "keyboard",
                     "monitor"}));
  COMMON_TRY(top.get("connect", c.connect));
  COMMON_TRY(top.get("token_file", c.token_file));
  COMMON_TRY(top.get("monitor_token_file", c.monitor_token_file));
  std::string role;
  COMMON_TRY(top.get("role", role));
  if (top.contains("role")) {
    auto parsed_role = parse_role(role, origin + ": " + top.field("role"));
    if (!parsed_role) return std::move(parsed_role).error();
    c.role = *parsed_role;
  }
  COMMON_TRY(top.get("resend_hz", c.resend_hz, NumberRange::closed(2.0, 200.0)));
  if (!c.connect.empty()) {
    auto hp = parse_host_port(c.connect);
    if (!hp) return top.error("connect", hp.error().message);
  }

  auto joystick = top.table("joystick");
  if (!joystick) return std::move(joystick).error();
  {
    const TomlTable& r = *joystick;
    COMMON_TRY(r.only({"device", "api", "linear_axis", "angular_axis", "invert_linear", "invert_angular",
                       "deadman_button", "evdev", "teach_buttons"}));
    auto& j = c.joystick;
    COMMON_TRY(r.get("device", j.device));
    std::string api = "auto";
    COMMON_TRY(r.get("api", api));
    if (api == "js") {
      j.api = JoystickApi::js;
    } else if (api == "evdev") {
      j.api = JoystickApi::evdev;
    } else if (api != "auto") {
      return r.error("api", "must be \"auto\", \"js\" or \"evdev\", got \"" + api + "\"");
    }
    COMMON_TRY(r.get("linear_axis", j.binding.linear_axis));
    COMMON_TRY(r.get("angular_axis", j.binding.angular_axis));
    COMMON_TRY(r.get("invert_linear", j.binding.invert_linear));
    COMMON_TRY(r.get("invert_angular", j.binding.invert_angular));
    COMMON_TRY(r.get("deadman_button", j.binding.deadman_button));
    if (j.binding.linear_axis == j.binding.angular_axis) {
      return r.error("angular_axis", std::to_string(j.binding.angular_axis) + ": must differ from linear_axis");
    }
    COMMON_TRY(r.get("teach_buttons", j.teach_buttons));
    if (auto b = apply_teach_buttons(j.teach_buttons, default_js_teach_buttons(), 255, j.binding.deadman_button); !b) {
      return r.error("teach_buttons", b.error().message);
    }
    auto evdev = r.table("evdev");
    if (!evdev) return std::move(evdev).error();
    const TomlTable& e = *evdev;
    COMMON_TRY(e.only({"linear_axis", "angular_axis", "invert_linear", "invert_angular", "deadman_button", "axis_min",
                       "axis_max", "axis_flat", "teach_buttons"}));
    COMMON_TRY(e.get("linear_axis", j.evdev.linear_axis, 0, ABS_MAX));
    COMMON_TRY(e.get("angular_axis", j.evdev.angular_axis, 0, ABS_MAX));
    COMMON_TRY(e.get("invert_linear", j.evdev.invert_linear));
    COMMON_TRY(e.get("invert_angular", j.evdev.invert_angular));
    COMMON_TRY(e.get("deadman_button", j.evdev.deadman_button, 0, KEY_MAX));
    if (j.evdev.linear_axis == j.evdev.angular_axis) {
      return e.error("angular_axis", std::to_string(j.evdev.angular_axis) + ": must differ from linear_axis");
    }
    COMMON_TRY(e.get("teach_buttons", j.evdev_teach_buttons));
    if (auto b = apply_teach_buttons(j.evdev_teach_buttons, default_evdev_teach_buttons(), KEY_MAX, j.evdev.deadman_button);
        !b) {
      return e.error("teach_buttons", b.error().message);
    }
    EvdevAxisRange& range = j.evdev_options.default_axis_range;
    COMMON_TRY(e.get("axis_min", range.min));
    COMMON_TRY(e.get("axis_max", range.max));
    COMMON_TRY(e.get("axis_flat", range.flat, 0));
    if (range.min >= range.max) {
      return e.error("axis_max", std::to_string(range.max) + ": must be above axis_min (" + std::to_string(range.min) + ")");
    }
  }
  auto teleop = top.table("teleop");
  if (!teleop) return std::move(teleop).error();
  if (teleop->raw() != nullptr) {
    const TomlTable& r = *teleop;
    COMMON_TRY(r.only({"deadzone", "expo", "max_linear_m_s", "max_angular_rad_s", "max_wheel_rad_s"}));
    auto& tc = c.teleop;
    COMMON_TRY(r.get("deadzone", tc.shaping.deadzone));
    COMMON_TRY(r.get("expo", tc.shaping.expo));
    COMMON_TRY(r.get("max_linear_m_s", tc.limits.max_linear_m_s));
    COMMON_TRY(r.get("max_angular_rad_s", tc.limits.max_angular_rad_s));
    COMMON_TRY(r.get("max_wheel_rad_s", tc.limits.max_wheel_rad_s));
    // The ranges live with the mapping (rcss::validate), shared with the flags.
    auto valid = validate(tc);
    if (!valid) return fail("config", origin + ": [teleop] " + valid.error().message);
  }
  auto keyboard = top.table("keyboard");
  if (!keyboard) return std::move(keyboard).error();
  {
    const TomlTable& r = *keyboard;
    COMMON_TRY(r.only({"linear_step", "angular_step"}));
    COMMON_TRY(r.get("linear_step", c.keyboard.linear_step, NumberRange::above_up_to(0.0, 1.0)));
    COMMON_TRY(r.get("angular_step", c.keyboard.angular_step, NumberRange::above_up_to(0.0, 1.0)));
  }
  auto monitor = top.table("monitor");
  if (!monitor) return std::move(monitor).error();
  {
    const TomlTable& r = *monitor;
    COMMON_TRY(r.only({"telemetry_hz", "reconnect_initial_s", "reconnect_max_s"}));
    auto& m = c.monitor;
    COMMON_TRY(r.get("telemetry_hz", m.telemetry_hz, NumberRange::above_up_to(0.0, 100.0)));
    COMMON_TRY(r.get("reconnect_initial_s", m.reconnect_initial_s, NumberRange::above_up_to(0.0, 60.0)));
    // The longest wait is at least the first one (read above, or its default).
    COMMON_TRY(r.get("reconnect_max_s", m.reconnect_max_s, NumberRange::closed(m.reconnect_initial_s, 3600.0)));
    if (m.reconnect_max_s < m.reconnect_initial_s) {
      return r.error("reconnect_max_s", "must be at least reconnect_initial_s");
    }
  }
  return {};
}

}  // namespace

const char* to_string(Role role) noexcept { return role == Role::control ? "control" : "monitor"; }

common::Result<Role> parse_role(const std::string& text, const std::string& origin) {
  if (text == "control") return Role::control;
  if (text == "monitor") return Role::monitor;
  return fail("usage", origin + ": role \"" + text + "\" is not control or monitor");
}

EnvLookup process_env() {
  return [](const char* name) -> std::optional<std::string> {
    const char* v = std::getenv(name);
    if (v == nullptr) return std::nullopt;
    return std::string(v);
  };
}

std::optional<std::string> default_config_path(const EnvLookup& env) {
  if (auto p = env("RCSS_CONFIG"); p && !p->empty()) return *p;
  if (auto x = env("XDG_CONFIG_HOME"); x && !x->empty()) return *x + "/rcss/rcss.toml";
  if (auto h = env("HOME"); h && !h->empty()) return *h + "/.config/rcss/rcss.toml";
  return std::nullopt;
}

common::Result<RcssConfig> parse_config(const std::string& text, const std::string& origin) {
  RcssConfig config;
  config.source = origin;
  auto root = common::parse_toml(text, origin_of(origin));
  if (!root) return std::move(root).error();
  COMMON_TRY(read_root(*root, origin, config));
  return config;
}

common::Result<RcssConfig> load_config_file(const std::string& path, bool must_exist) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (errno == ENOENT && !must_exist) return RcssConfig{};
    return fail("config", "cannot read config " + path + ": " + std::strerror(errno));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return fail("config", "cannot read config " + path + ": read error");
  auto config = parse_config(text.str(), path);
  if (!config) return config;
  // Paths in the file are relative to its directory (common/paths.hpp); "~/"
  // is expanded later, from $HOME.
  const std::string dir = common::config_dir(path);
  for (std::string* p : {&config->token_file, &config->monitor_token_file, &config->joystick.device}) {
    *p = common::resolve_path(dir, *p);
  }
  return config;
}

common::Result<void> apply_env(RcssConfig& config, const EnvLookup& env) {
  if (auto v = env("RCSS_CONNECT"); v && !v->empty()) {
    auto hp = parse_host_port(*v);
    if (!hp) return fail("config", "RCSS_CONNECT: " + hp.error().message);
    config.connect = *v;
  }
  if (auto v = env("RCSS_TOKEN_FILE"); v) config.token_file = *v;
  if (auto v = env("RCSS_MONITOR_TOKEN_FILE"); v) config.monitor_token_file = *v;
  if (auto v = env("RCSS_ROLE"); v && !v->empty()) {
    auto role = parse_role(*v, "RCSS_ROLE");
    if (!role) return std::move(role).error();
    config.role = *role;
  }
  return {};
}

common::Result<HostPort> parse_host_port(const std::string& text) {
  HostPort hp;
  std::string port_text;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':') {
      return fail("usage", "address \"" + text + "\" is not [IPV6]:PORT");
    }
    hp.host = text.substr(1, close - 1);
    port_text = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string::npos || colon == 0 || text.find(':') != colon) {
      return fail("usage", "address \"" + text + "\" is not HOST:PORT");
    }
    hp.host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
  }
  if (port_text.empty() || port_text.size() > 5 ||
      port_text.find_first_not_of("0123456789") != std::string::npos) {
    return fail("usage", "address \"" + text + "\": port \"" + port_text + "\" is not a number");
  }
  const long port = std::strtol(port_text.c_str(), nullptr, 10);
  if (port < 1 || port > 65535) {
    return fail("usage", "address \"" + text + "\": port " + port_text + " is not in 1..65535");
  }
  hp.port = static_cast<std::uint16_t>(port);
  return hp;
}

common::Result<std::string> read_token_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return fail("token", "cannot read token file " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) return fail("token", "token file " + path + " is not a regular file");
  COMMON_TRY(common::check_private_file(path, "token file", "token"));
  std::ifstream in(path);
  if (!in) return fail("token", "cannot read token file " + path + ": " + std::strerror(errno));
  std::string line;
  std::getline(in, line);
  const auto first = line.find_first_not_of(" \t\r\n");
  const auto last = line.find_last_not_of(" \t\r\n");
  if (first == std::string::npos) return fail("token", "token file " + path + " is empty");
  return line.substr(first, last - first + 1);
}

std::string expand_home(const std::string& path, const EnvLookup& env) {
  if (path.rfind("~/", 0) == 0) {
    if (auto home = env("HOME"); home && !home->empty()) return *home + path.substr(1);
  }
  return path;
}

}  // namespace rcss
