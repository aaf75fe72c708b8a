#include "rcss/config.hpp"

#include <sys/stat.h>

#include <toml++/toml.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <string_view>

namespace rcss {
namespace {

using common::fail;

// One TOML table being read: every key must be known, every value typed.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string origin, std::string section)
      : table_(table), origin_(std::move(origin)), section_(std::move(section)) {}

  std::string where(std::string_view key) const {
    std::string w = origin_ + ": ";
    if (!section_.empty()) w += "[" + section_ + "] ";
    w += std::string(key);
    return w;
  }

  common::Result<void> only(std::initializer_list<std::string_view> keys) const {
    const std::set<std::string_view> known(keys);
    for (const auto& [key, node] : table_) {
      if (known.count(key.str()) == 0) {
        return fail("config", where(key.str()) + ": unknown key (see rcss/README.md for the keys)");
      }
    }
    return {};
  }

  common::Result<void> read(std::string_view key, std::string& out) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) return {};
    if (const auto* s = node->as_string()) {
      out = s->get();
      return {};
    }
    return fail("config", where(key) + ": expected a string");
  }

  common::Result<void> read(std::string_view key, double& out) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) return {};
    if (const auto* f = node->as_floating_point()) {
      out = f->get();
    } else if (const auto* i = node->as_integer()) {
      out = static_cast<double>(i->get());
    } else {
      return fail("config", where(key) + ": expected a number");
    }
    if (!std::isfinite(out)) return fail("config", where(key) + ": expected a finite number");
    return {};
  }

  common::Result<void> read(std::string_view key, bool& out) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) return {};
    if (const auto* b = node->as_boolean()) {
      out = b->get();
      return {};
    }
    return fail("config", where(key) + ": expected true or false");
  }

  common::Result<void> read_index(std::string_view key, std::uint8_t& out) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) return {};
    const auto* i = node->as_integer();
    if (i == nullptr) return fail("config", where(key) + ": expected an integer");
    const std::int64_t v = i->get();
    if (v < 0 || v > 255) {
      return fail("config", where(key) + " = " + std::to_string(v) + ": must be in 0..255");
    }
    out = static_cast<std::uint8_t>(v);
    return {};
  }

  const toml::table* sub(std::string_view key, common::Error& error, bool& failed) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) return nullptr;
    if (const auto* t = node->as_table()) return t;
    failed = true;
    error = common::Error{"config", origin_ + ": " + std::string(key) + ": expected a table [" +
                                        std::string(key) + "]"};
    return nullptr;
  }

 private:
  const toml::table& table_;
  std::string origin_;
  std::string section_;
};

#define RCSS_TRY(expr)                        \
  do {                                        \
    auto rcss_try_result = (expr);            \
    if (!rcss_try_result) return std::move(rcss_try_result).error(); \
  } while (false)

std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

common::Result<void> check_range(const std::string& where, double v, double lo, bool lo_open,
                                 double hi, bool hi_open) {
  const bool ok = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (ok) return {};
  return fail("config", where + " = " + number_text(v) + ": must be in " + (lo_open ? "(" : "[") +
                            number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]"));
}

common::Result<void> read_root(const toml::table& root, const std::string& origin, RcssConfig& c) {
  const TableReader top(root, origin, "");
  RCSS_TRY(top.only({"connect", "token_file", "monitor_token_file", "role", "resend_hz", "joystick", "teleop", "keyboard",
                     "monitor"}));
  RCSS_TRY(top.read("connect", c.connect));
  RCSS_TRY(top.read("token_file", c.token_file));
  RCSS_TRY(top.read("monitor_token_file", c.monitor_token_file));
  std::string role;
  RCSS_TRY(top.read("role", role));
  if (root.contains("role")) {
    auto parsed_role = parse_role(role, top.where("role"));
    if (!parsed_role) return std::move(parsed_role).error();
    c.role = *parsed_role;
  }
  RCSS_TRY(top.read("resend_hz", c.resend_hz));
  RCSS_TRY(check_range(top.where("resend_hz"), c.resend_hz, 2.0, false, 200.0, false));
  if (!c.connect.empty()) {
    auto hp = parse_host_port(c.connect);
    if (!hp) return fail("config", top.where("connect") + ": " + hp.error().message);
  }

  common::Error error;
  bool failed = false;
  if (const auto* t = top.sub("joystick", error, failed)) {
    const TableReader r(*t, origin, "joystick");
    RCSS_TRY(r.only({"device", "linear_axis", "angular_axis", "invert_linear", "invert_angular",
                     "deadman_button"}));
    auto& j = c.joystick;
    RCSS_TRY(r.read("device", j.device));
    RCSS_TRY(r.read_index("linear_axis", j.binding.linear_axis));
    RCSS_TRY(r.read_index("angular_axis", j.binding.angular_axis));
    RCSS_TRY(r.read("invert_linear", j.binding.invert_linear));
    RCSS_TRY(r.read("invert_angular", j.binding.invert_angular));
    RCSS_TRY(r.read_index("deadman_button", j.binding.deadman_button));
    if (j.binding.linear_axis == j.binding.angular_axis) {
      return fail("config", r.where("angular_axis") + " = " + std::to_string(j.binding.angular_axis) +
                                ": must differ from linear_axis");
    }
  }
  if (failed) return error;
  if (const auto* t = top.sub("teleop", error, failed)) {
    const TableReader r(*t, origin, "teleop");
    RCSS_TRY(r.only({"deadzone", "expo", "max_linear_m_s", "max_angular_rad_s", "max_wheel_rad_s"}));
    auto& tc = c.teleop;
    RCSS_TRY(r.read("deadzone", tc.shaping.deadzone));
    RCSS_TRY(r.read("expo", tc.shaping.expo));
    RCSS_TRY(r.read("max_linear_m_s", tc.limits.max_linear_m_s));
    RCSS_TRY(r.read("max_angular_rad_s", tc.limits.max_angular_rad_s));
    RCSS_TRY(r.read("max_wheel_rad_s", tc.limits.max_wheel_rad_s));
    auto valid = validate(tc);
    if (!valid) return fail("config", origin + ": [teleop] " + valid.error().message);
  }
  if (failed) return error;
  if (const auto* t = top.sub("keyboard", error, failed)) {
    const TableReader r(*t, origin, "keyboard");
    RCSS_TRY(r.only({"linear_step", "angular_step"}));
    RCSS_TRY(r.read("linear_step", c.keyboard.linear_step));
    RCSS_TRY(r.read("angular_step", c.keyboard.angular_step));
    RCSS_TRY(check_range(r.where("linear_step"), c.keyboard.linear_step, 0.0, true, 1.0, false));
    RCSS_TRY(check_range(r.where("angular_step"), c.keyboard.angular_step, 0.0, true, 1.0, false));
  }
  if (failed) return error;
  if (const auto* t = top.sub("monitor", error, failed)) {
    const TableReader r(*t, origin, "monitor");
    RCSS_TRY(r.only({"telemetry_hz", "reconnect_initial_s", "reconnect_max_s"}));
    auto& m = c.monitor;
    RCSS_TRY(r.read("telemetry_hz", m.telemetry_hz));
    RCSS_TRY(r.read("reconnect_initial_s", m.reconnect_initial_s));
    RCSS_TRY(r.read("reconnect_max_s", m.reconnect_max_s));
    RCSS_TRY(check_range(r.where("telemetry_hz"), m.telemetry_hz, 0.0, true, 100.0, false));
    RCSS_TRY(check_range(r.where("reconnect_initial_s"), m.reconnect_initial_s, 0.0, true, 60.0, false));
    RCSS_TRY(check_range(r.where("reconnect_max_s"), m.reconnect_max_s, m.reconnect_initial_s, false,
                         3600.0, false));
  }
  if (failed) return error;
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
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << origin << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
        << e.description();
    return fail("config", out.str());
  }
  RCSS_TRY(read_root(root, origin, config));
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
  return parse_config(text.str(), path);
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
  if ((st.st_mode & (S_IRWXG | S_IRWXO)) != 0) {
    return fail("token", "token file " + path + " is accessible by group or others; run: chmod 600 " + path);
  }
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
