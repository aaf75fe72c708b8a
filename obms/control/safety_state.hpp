#pragma once
// The daemon's state as typed values, so that nothing outside obms/modes has
// to compare mode names (DESIGN.md: "nothing compares mode names"): the
// safety state that overrides every mode, and what the active mode declares
// about itself (obms/modes/mode.hpp). The mode machine owns the state, the
// supervisor copies it into the Snapshot each tick, and the front ends read
// it from there. Header only, so the watchers' libraries and the tools can
// read a state name without linking the daemon.

#include <cstdint>
#include <string_view>

namespace obms {

/// Safety states that override every mode (PROTOCOL.md section 6).
enum class SafetyState : std::uint8_t { normal, estop, fault };

/// Wire name of a safety state: "estop" and "fault" are what `mode` shows
/// while stopped (welcome.modes lists them); "normal" never goes on the wire
/// (the active mode's name is shown instead).
[[nodiscard]] constexpr std::string_view to_string(SafetyState s) noexcept {
  switch (s) {
    case SafetyState::normal: return "normal";
    case SafetyState::estop: return "estop";
    case SafetyState::fault: return "fault";
  }
  return "normal";
}

/// The safety state a state's wire name stands for (a telemetry or status
/// `mode`, a stored sample's mode, a set_mode request): estop or fault for
/// their names, normal for every mode's name. No mode may take these names
/// (ModeRegistry::add refuses them), so the mapping is exact.
[[nodiscard]] constexpr SafetyState safety_of_state_name(std::string_view state) noexcept {
  if (state == to_string(SafetyState::estop)) return SafetyState::estop;
  if (state == to_string(SafetyState::fault)) return SafetyState::fault;
  return SafetyState::normal;
}

/// How a mode takes the operator's drive commands (PROTOCOL.md section 6).
enum class DrivePolicy : std::uint8_t {
  none,                ///< drive is refused (wrong_mode)
  operator_drives,     ///< the operator drives: no fresh command is a deadman stop (teleop)
  operator_overrides,  ///< the mode drives; a fresh command overrides it, and its end simply hands back (autonomous)
};

/// What the active mode declares (Mode::drive_policy, moves, needs_operator)
/// as it applies now: while stopped (estop, fault) no mode runs, so every
/// flag is off and drive is refused.
struct ModeFlags {
  DrivePolicy drive_policy = DrivePolicy::none;  ///< how drive commands apply now
  bool moves = false;                            ///< the robot may move now
  bool needs_operator = false;                   ///< losing the operator ends the active mode
  friend bool operator==(const ModeFlags&, const ModeFlags&) = default;
};

}  // namespace obms
