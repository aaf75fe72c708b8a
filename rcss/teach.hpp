#pragma once
// rcss teach: one terminal for the paper's whole procedure (issue 29). The
// operator starts demonstrations, trials and resets, ends them with success
// or failure, discards a demonstration that went wrong, consolidates and
// saves the network, places the simulated robot at the world's next start,
// and drives with the keyboard, all while rcss holds the operator lease: a
// released lease would send obms to idle and pause the open episode.
//
// The screen is a help line, one message line per action, and a status line
// redrawn in place when it changes: the counts (from episode replies and
// status), units and mode from telemetry, the open episode.

#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "proto/messages.hpp"
#include "rcss/command_scheduler.hpp"
#include "rcss/config.hpp"
#include "rcss/teach_buttons.hpp"
#include "rcss/teleop_mapping.hpp"

namespace proto {
class Client;
}

namespace rcss {

class CommandSource;
class RawTerminal;
class SignalWatch;

/// The teach key of one byte (outside an escape sequence).
[[nodiscard]] TeachAction teach_action(unsigned char byte) noexcept;

/// The key list shown at start, by 'h' and in `rcss teach --help`.
[[nodiscard]] const char* teach_keys_help() noexcept;

/// The counts object of PROTOCOL.md section 7.2.
struct EpisodeCounts {
  std::uint64_t demonstrations = 0;
  std::uint64_t discarded = 0;
  std::uint64_t trials = 0;
  std::uint64_t successes = 0;
  std::uint64_t takeovers = 0;
  std::uint64_t corrections = 0;
  std::uint64_t resets = 0;
};

/// The session's settings.
struct TeachOptions {
  TeleopConfig teleop;             ///< after teleop_for_robot()
  KeyboardSettings keys;           ///< speed steps
  ScheduleSettings schedule;       ///< drive resend
  std::vector<proto::PlanarPose> starts;  ///< the world's starts, for 'p' (empty: 'p' says so)
  std::string model_name;          ///< for 'm' (empty: obms's default)
  /// A joystick (JoystickSource or EvdevSource) drives instead of the
  /// keyboard's drive keys; null = keyboard. Its deadman rules apply.
  CommandSource* stick = nullptr;
  /// The buttons pressed since the last call, in order (js number or evdev code).
  std::function<std::vector<std::size_t>()> take_presses;
  /// Buttons and their actions, acted on when pressed (not while held).
  std::vector<std::pair<std::size_t, TeachAction>> buttons;
};

/// Why the session ended.
struct TeachOutcome {
  std::optional<common::Error> error;  ///< nullopt = the operator quit
  int signal = 0;                      ///< a terminating signal to re-raise, 0 = none
  EpisodeCounts counts;                ///< as last shown
  std::uint32_t units = 0;             ///< as last shown
  std::optional<std::uint64_t> open_episode;  ///< an episode left open at the end
};

/// The counts as printed on the status line and at the end
/// ("demos 2 (discarded 1)  trials 5  successes 4 ...").
[[nodiscard]] std::string counts_text(const EpisodeCounts& counts, std::uint32_t units);

/// Reads the world file's "starts" ([[x, y, heading_deg], ...]).
[[nodiscard]] common::Result<std::vector<proto::PlanarPose>> read_world_starts(const std::string& path);

/// Runs the session on a connected control client, reading keys from
/// `terminal` (in raw mode; restored while suspended by SIGTSTP) and drawing
/// on `out`, until q/Ctrl-C/Ctrl-D, a signal, or a lost link or lease.
TeachOutcome run_teach(proto::Client& client, RawTerminal& terminal, std::FILE* out, SignalWatch* signals,
                       const TeachOptions& options);

}  // namespace rcss
