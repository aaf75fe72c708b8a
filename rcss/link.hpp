#pragma once
// From rcss settings to a connected proto::Client: address, role, token file,
// the name shown to others. Errors keep the library's and the server's codes
// (exit_code_for() maps them) and say what to do.

#include <memory>
#include <optional>
#include <string>

#include "common/result.hpp"
#include "proto/client.hpp"
#include "rcss/config.hpp"
#include "rcss/teleop_mapping.hpp"

namespace rcss {

/// What a subcommand connects with (the config after environment and
/// command line).
struct LinkSettings {
  std::string connect;             ///< HOST:PORT
  Role role = Role::control;       ///< resolved role
  std::string token_file;          ///< for this role; empty = none
  bool takeover = false;           ///< control: take the lease if the daemon allows it
  std::string name;                ///< shown to others; empty = "rcss:USER@HOST"
  std::chrono::milliseconds timeout{5000};  ///< connect, handshake, requests
};

/// The role's token file per the config: monitor_token_file for a monitor
/// when set, else token_file (with "~/" expanded).
[[nodiscard]] std::string token_file_for(const RcssConfig& config, Role role, const EnvLookup& env);

/// "rcss:USER@HOST" (truncated to the protocol's 64 bytes).
[[nodiscard]] std::string default_client_name(const EnvLookup& env);

/// Connects and completes the handshake.
[[nodiscard]] common::Result<std::unique_ptr<proto::Client>> open_link(const LinkSettings& settings,
                                                                        const EnvLookup& env);

/// The robot's drive geometry from the daemon's welcome (falls back to the
/// defaults when the welcome lacks it), and the daemon's wheel limit folded
/// into `config.limits.max_wheel_rad_s`.
[[nodiscard]] TeleopConfig teleop_for_robot(TeleopConfig config, const proto::Welcome& welcome);

/// Rewords a few errors so the one line says what to do (e.g. lease_held
/// names the holder, auth_failed names the token file).
[[nodiscard]] common::Error explain(common::Error error, const LinkSettings& settings);

}  // namespace rcss
