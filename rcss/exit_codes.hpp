#pragma once
// rcss exit statuses (documented in rcss/README.md). Scripts match on them,
// so they never change meaning.

#include <string_view>

#include "common/result.hpp"

namespace rcss {

/// What the process tells its caller.
enum class ExitCode : int {
  ok = 0,                ///< done
  internal = 1,          ///< unexpected failure (a bug, or the daemon's "internal")
  usage = 2,             ///< bad command line, config file or environment
  connect_failed = 3,    ///< cannot reach obms (resolve, connect, handshake timeout, a peer that is not obms)
  auth_refused = 4,      ///< token missing, unreadable or refused; protocol version refused
  lease_held = 5,        ///< another operator holds the lease, or it was taken from us
  refused = 6,           ///< the daemon refused the request (illegal mode change, wrong mode, ...)
  link_lost = 7,         ///< the connection dropped while working (robot stopped by the daemon)
  device_lost = 8,       ///< the joystick went away (stop sent)
  robot_stopped = 9,     ///< the daemon stopped the robot during a drive (estop, fault, idle)
};

/// The exit status for an error, by its code (library and server codes of
/// PROTOCOL.md, and rcss's own: usage, config, token, joystick, terminal).
[[nodiscard]] ExitCode exit_code_for(const common::Error& error) noexcept;

/// The process exit status as an int.
[[nodiscard]] constexpr int to_int(ExitCode code) noexcept { return static_cast<int>(code); }

}  // namespace rcss
