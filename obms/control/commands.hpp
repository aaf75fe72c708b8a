#pragma once
// Typed commands: what the io thread's request decoder (obms/net/
// request_decoder.hpp) makes of a request line, and the only form in which
// requests reach the control thread. Each struct's fields are already
// checked (types, ranges, names); what depends on the daemon's state (mode,
// lease, the teaching settings in force) is checked where it is executed.
// PROTOCOL.md section 7 is the wire form of each.

#include <cstdint>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "store/retrain.hpp"

namespace obms {

struct SetModeCmd { std::string mode; };
/// set_learning: `on`, and the teaching fields that were present.
struct SetLearningCmd {
  bool on = false;
  std::optional<double> perturb_turn;
  std::optional<double> perturb_tau_s;   ///< [s]
  bool perturb_max_given = false;        ///< perturb_max was present (null = back to the default)
  std::optional<double> perturb_max;
  std::optional<std::uint64_t> perturb_seed;
};
struct EstopCmd {};
struct ResetCmd {};
struct ModelInfoCmd {};
struct ModelSaveCmd { std::string name; };
struct ModelLoadCmd { std::string name; };
struct ModelResetCmd {};
struct ModelConsolidateCmd {};
struct LockstepCmd { bool enable = false; };
struct SimPlaceCmd { double x_m = 0, y_m = 0, heading_deg = 0; };
struct SimNoiseCmd { double scale = 1.0; };
struct SimReseedCmd { std::uint64_t seed = 0; };
struct SessionStartCmd { std::string operator_name; std::string note; };
struct SessionStopCmd {};
struct SessionListCmd {};
struct ReplayCmd { std::int64_t session = 0; double rate = 1.0; };
struct ReplayStopCmd {};
struct RetrainCmd {
  store::RetrainRequest request;
  std::string name;  ///< model file name inside [model] dir
  bool load = false; ///< load the result when done (idle only)
};

/// Every request the control thread executes.
using Command = std::variant<SetModeCmd, SetLearningCmd, EstopCmd, ResetCmd, ModelInfoCmd, ModelSaveCmd, ModelLoadCmd,
                             ModelResetCmd, ModelConsolidateCmd, LockstepCmd, SimPlaceCmd, SimNoiseCmd, SimReseedCmd,
                             SessionStartCmd, SessionStopCmd, SessionListCmd, ReplayCmd, ReplayStopCmd, RetrainCmd>;

/// The wire name of a command (its request type).
[[nodiscard]] const char* command_name(const Command& c) noexcept;

}  // namespace obms
