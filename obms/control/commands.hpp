#pragma once
// Typed commands: what the io thread's request decoder (obms/net/
// request_decoder.hpp) makes of a request line, and the only form in which
// requests reach the control thread. Each struct's fields are already
// checked (types, ranges, names); what depends on the daemon's state (mode,
// lease, the teaching settings in force) is checked where it is executed.
// PROTOCOL.md section 7 is the wire form of each; kType is its request type.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "obms/control/episodes.hpp"
#include "store/retrain.hpp"

namespace obms {

struct SetModeCmd {
  static constexpr const char* kType = "set_mode"; std::string mode; };
/// set_learning: `on`, and the teaching fields that were present.
struct SetLearningCmd {
  static constexpr const char* kType = "set_learning";
  bool on = false;
  std::optional<double> perturb_turn;
  std::optional<double> perturb_tau_s;   ///< [s]
  bool perturb_max_given = false;        ///< perturb_max was present (null = back to the default)
  std::optional<double> perturb_max;
  std::optional<std::uint64_t> perturb_seed;
};
struct EstopCmd {
  static constexpr const char* kType = "estop";};
struct ResetCmd {
  static constexpr const char* kType = "reset";};
struct ModelInfoCmd {
  static constexpr const char* kType = "model_info";};
struct ModelSaveCmd {
  static constexpr const char* kType = "model_save"; std::string name; };
struct ModelLoadCmd {
  static constexpr const char* kType = "model_load"; std::string name; };
struct ModelResetCmd {
  static constexpr const char* kType = "model_reset";};
struct ModelConsolidateCmd {
  static constexpr const char* kType = "model_consolidate";};
struct LockstepCmd {
  static constexpr const char* kType = "lockstep"; bool enable = false; };
struct OdometryResetCmd {
  static constexpr const char* kType = "odometry_reset"; double x_m = 0, y_m = 0, heading_deg = 0; };
struct SimPlaceCmd {
  static constexpr const char* kType = "sim_place"; double x_m = 0, y_m = 0, heading_deg = 0; };
struct SimNoiseCmd {
  static constexpr const char* kType = "sim_noise"; double scale = 1.0; };
struct SimReseedCmd {
  static constexpr const char* kType = "sim_reseed"; std::uint64_t seed = 0; };
struct SessionStartCmd {
  static constexpr const char* kType = "session_start"; std::string operator_name; std::string note; };
struct SessionStopCmd {
  static constexpr const char* kType = "session_stop";};
struct SessionListCmd {
  static constexpr const char* kType = "session_list";
  static constexpr std::size_t kDefaultLimit = 100;
  static constexpr std::size_t kMaxLimit = 1000;
  std::optional<std::int64_t> before;  ///< only sessions with a smaller id (paging back)
  std::size_t limit = kDefaultLimit;   ///< at most this many, the newest of those
};
struct ReplayCmd {
  static constexpr const char* kType = "replay"; std::int64_t session = 0; double rate = 1.0; };
struct ReplayStopCmd {
  static constexpr const char* kType = "replay_stop";};
struct RetrainCmd {
  static constexpr const char* kType = "retrain";
  store::RetrainRequest request;
  std::string name;  ///< model file name inside [model] dir
  bool load = false; ///< load the result when done (idle only)
};

/// episode_start: a demonstration, trial or reset begins (section 7.2).
struct EpisodeStartCmd {
  static constexpr const char* kType = "episode_start";
  EpisodeKind kind = EpisodeKind::demonstration;
  std::string note;
  std::string operator_name;  ///< the client's hello name
};
/// episode_end: the open episode ends with an outcome.
struct EpisodeEndCmd {
  static constexpr const char* kType = "episode_end";
  EpisodeOutcome outcome = EpisodeOutcome::success;
  std::string reason;  ///< '' = "operator"
  std::string note;
  bool discard = false;  ///< undo what it taught (demonstration, correction)
};

/// episode_list: the episodes of a recorded session (the database's rows).
struct EpisodeListCmd {
  static constexpr const char* kType = "episode_list";
  std::optional<std::int64_t> session;  ///< none = the session being recorded
};

/// Every request the control thread executes.
using Command = std::variant<SetModeCmd, SetLearningCmd, EstopCmd, ResetCmd, ModelInfoCmd, ModelSaveCmd, ModelLoadCmd,
                             ModelResetCmd, ModelConsolidateCmd, LockstepCmd, OdometryResetCmd, SimPlaceCmd, SimNoiseCmd, SimReseedCmd,
                             SessionStartCmd, SessionStopCmd, SessionListCmd, ReplayCmd, ReplayStopCmd, RetrainCmd,
                             EpisodeStartCmd, EpisodeEndCmd, EpisodeListCmd>;

/// The wire name of a command (its request type).
[[nodiscard]] inline const char* command_name(const Command& c) noexcept {
  return std::visit([](const auto& cmd) { return std::decay_t<decltype(cmd)>::kType; }, c);
}

}  // namespace obms
