#include "rcss/link.hpp"

#include <unistd.h>

#include <array>

namespace rcss {

std::string token_file_for(const RcssConfig& config, Role role, const EnvLookup& env) {
  const std::string& file =
      role == Role::monitor && !config.monitor_token_file.empty() ? config.monitor_token_file : config.token_file;
  return expand_home(file, env);
}

std::string default_client_name(const EnvLookup& env) {
  std::array<char, 256> host{};
  if (::gethostname(host.data(), host.size() - 1) != 0) host[0] = '\0';
  std::string user = env("USER").value_or(env("LOGNAME").value_or("user"));
  std::string name = "rcss:" + user + "@" + (host[0] != '\0' ? std::string(host.data()) : "localhost");
  if (name.size() > 64) name.resize(64);
  return name;
}

common::Result<std::unique_ptr<proto::Client>> open_link(const LinkSettings& s, const EnvLookup& env) {
  auto hp = parse_host_port(s.connect);
  if (!hp) return std::move(hp).error();
  proto::ClientOptions options;
  options.host = hp->host;
  options.port = hp->port;
  options.role = s.role == Role::control ? proto::Role::control : proto::Role::monitor;
  options.name = s.name.empty() ? default_client_name(env) : s.name;
  // obms refuses a monitor's hello with takeover (bad_field): the global
  // --takeover flag only concerns the commands that drive.
  options.takeover = s.takeover && s.role == Role::control;
  options.timeout = s.timeout;
  if (!s.token_file.empty()) {
    auto token = read_token_file(s.token_file);
    if (!token) return std::move(token).error();
    options.token = std::move(*token);
  }
  auto client = proto::Client::connect(std::move(options));
  if (!client) return explain(std::move(client).error(), s);
  return client;
}

TeleopConfig teleop_for_robot(TeleopConfig config, const proto::Welcome& w) {
  if (w.wheel_radius_m > 0.0) config.geometry.wheel_radius_m = w.wheel_radius_m;
  if (w.wheel_base_m > 0.0) config.geometry.wheel_base_m = w.wheel_base_m;
  if (w.max_wheel_speed_rad_s > 0.0 && w.max_wheel_speed_rad_s < config.limits.max_wheel_rad_s) {
    config.limits.max_wheel_rad_s = w.max_wheel_speed_rad_s;
  }
  return config;
}

common::Error explain(common::Error e, const LinkSettings& s) {
  if (e.code == "auth_failed") {
    if (s.token_file.empty()) {
      e.message += " (set token_file in rcss.toml, RCSS_TOKEN_FILE or --token-file)";
    } else {
      e.message = "obms refused the token in " + s.token_file + " for role " + to_string(s.role) + ": " + e.message;
    }
  } else if (e.code == "lease_held") {
    // The daemon's words name the holder; say it in rcss's terms.
    const std::string server_hint = "connect with takeover to take it";
    if (const auto at = e.message.find(server_hint); at != std::string::npos) {
      e.message.replace(at, server_hint.size(), "rcss --takeover takes it");
    }
    e.message += "; rcss --role monitor only watches";
  }
  return e;
}

}  // namespace rcss
