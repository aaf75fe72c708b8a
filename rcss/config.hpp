#pragma once
// The operator's settings: ~/.config/rcss/rcss.toml (every key documented in
// rcss/README.md, example in rcss/rcss.example.toml), then the environment,
// then the command line. Missing file = defaults; a malformed file, an
// unknown key or a value out of range is an error naming the file, the key
// and the value (a typo in a deadman setting must not pass silently).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "common/result.hpp"
#include "rcss/joystick_teleop.hpp"
#include "rcss/teleop_mapping.hpp"

namespace rcss {

/// The two client roles of the protocol.
enum class Role : std::uint8_t { control, monitor };

/// "control" / "monitor".
[[nodiscard]] const char* to_string(Role role) noexcept;
/// Parses "control" / "monitor"; the error names `origin` (e.g. "--role").
[[nodiscard]] common::Result<Role> parse_role(const std::string& text, const std::string& origin);

/// Joystick device and control assignment ([joystick]).
struct JoystickSettings {
  std::string device = "/dev/input/js0";  ///< any path: device node, FIFO
  /// "js" / "evdev" forces the reader; unset ("auto") picks it by the path
  /// (eventN / jsN) or by probing the node (choose_joystick_api).
  std::optional<JoystickApi> api;
  JoystickBinding binding;       ///< js API: axis and button numbers
  EvdevBinding evdev;            ///< evdev ([joystick.evdev]): ABS_* and BTN_* codes
  EvdevOptions evdev_options;    ///< evdev axis range for a pipe/FIFO (a device reports its own)
  /// rcss teach's buttons over default_js_teach_buttons() ([joystick]
  /// teach_buttons, apply_teach_buttons(); checked when read)
  std::string teach_buttons;
  /// the same over default_evdev_teach_buttons() ([joystick.evdev] teach_buttons)
  std::string evdev_teach_buttons;
};

/// Keyboard teleoperation ([keyboard]).
struct KeyboardSettings {
  double linear_step = 0.1;   ///< (0, 1] fraction of max_linear_m_s per key press
  double angular_step = 0.1;  ///< (0, 1] fraction of max_angular_rad_s per key press
};

/// The live view ([monitor]).
struct MonitorSettings {
  double telemetry_hz = 10.0;        ///< (0, 100] rate asked of the daemon
  double reconnect_initial_s = 0.5;  ///< first wait after a lost link [s]
  double reconnect_max_s = 10.0;     ///< longest wait between attempts [s]
};

/// Everything rcss reads from its config file.
struct RcssConfig {
  std::string connect = "127.0.0.1:7411";  ///< HOST:PORT of obms
  std::string token_file;          ///< token for the control role (and monitor, unless monitor_token_file); empty = none
  std::string monitor_token_file;  ///< token for the monitor role; empty = token_file
  /// Role asked for at the handshake; unset = by subcommand (read-only
  /// subcommands connect as monitor, the others as control).
  std::optional<Role> role;
  JoystickSettings joystick;
  /// Deadzone, expo and limits; the geometry is the robot's, taken from the
  /// daemon's welcome at connect time.
  TeleopConfig teleop;
  double resend_hz = 20.0;  ///< [Hz] drive command rate while the stick is still
  KeyboardSettings keyboard;
  MonitorSettings monitor;
  std::string source = "defaults";  ///< where the values came from (for messages)
};

/// Reads environment variables (injected so tests do not touch the process).
using EnvLookup = std::function<std::optional<std::string>(const char* name)>;
/// The process environment.
[[nodiscard]] EnvLookup process_env();

/// The config path: $RCSS_CONFIG, else $XDG_CONFIG_HOME/rcss/rcss.toml,
/// else $HOME/.config/rcss/rcss.toml; nullopt when none can be formed.
[[nodiscard]] std::optional<std::string> default_config_path(const EnvLookup& env);

/// Parses TOML text (`origin` names it in errors) over the defaults.
[[nodiscard]] common::Result<RcssConfig> parse_config(const std::string& text, const std::string& origin);
/// Loads `path`; a missing file gives the defaults when `must_exist` is false.
/// Relative token_file, monitor_token_file and joystick.device are relative
/// to the file's directory (environment variables and flags stay relative to
/// the working directory).
[[nodiscard]] common::Result<RcssConfig> load_config_file(const std::string& path, bool must_exist);
/// Applies RCSS_CONNECT, RCSS_TOKEN_FILE, RCSS_MONITOR_TOKEN_FILE and RCSS_ROLE.
[[nodiscard]] common::Result<void> apply_env(RcssConfig& config, const EnvLookup& env);

/// Splits "HOST:PORT" ("[v6]:PORT" too); the error names `text`.
struct HostPort {
  std::string host;
  std::uint16_t port = 0;
};
[[nodiscard]] common::Result<HostPort> parse_host_port(const std::string& text);

/// Reads a token file: the first line, surrounding whitespace removed.
/// Refuses a file readable by group or others (like ssh does with keys),
/// an empty file, or one that cannot be read; the error names the file.
[[nodiscard]] common::Result<std::string> read_token_file(const std::string& path);

/// Expands a leading "~/" with $HOME.
[[nodiscard]] std::string expand_home(const std::string& path, const EnvLookup& env);

}  // namespace rcss
