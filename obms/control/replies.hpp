#pragma once
// Typed answers: what the control thread (and the worker's completions)
// make of a request, before anything is JSON. The io thread's reply encoder
// (obms/net/reply_encoder.hpp) is the only place that turns them into the
// wire form of PROTOCOL.md section 7, so a field is named once, on the side
// that speaks the protocol; the control thread builds no protocol objects.
//
// Errors carry a proto::ErrorCode, never a string: a code the wire does not
// know cannot be sent by mistake. Errors from below (the learner, the store,
// the HAL) keep their own string codes (common::Error); reply_error() is the
// one place that maps them onto the protocol's codes.

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "common/result.hpp"
#include "obms/control/episodes.hpp"
#include "proto/errors.hpp"
#include "store/reader.hpp"

namespace obms {

/// The teaching perturbation's settings in force ([teaching], set_learning):
/// the Snapshot's copy and set_learning's result.
struct TeachingSettings {
  double perturb_turn = 0.0;            ///< sigma, fraction of scale_rad_s
  double perturb_tau_s = 0.3;           ///< [s] OU time constant
  double perturb_max = 0.0;             ///< bound on |d| in force, fraction of scale_rad_s
  bool perturb_max_default = true;      ///< perturb_max is the default (2.5 x perturb_turn, at most 0.5)
  std::uint64_t perturb_seed = 1;       ///< RNG seed
  double scale_rad_s = 0.0;             ///< [rad/s] maximum wheel speed the fractions refer to
  std::uint64_t changes = 0;            ///< counts set_learning requests that (re)configured it
};

/// The network as status.model and the model requests show it (from a
/// Snapshot: obms/blackboard.hpp model_summary()).
struct ModelSummary {
  std::uint32_t units = 0;
  std::uint32_t inputs = 0;             ///< network input dimension
  std::uint64_t observations = 0;
  std::uint64_t samples_used = 0;
  std::uint64_t kept_samples = 0;
  bool mirror = false;
  std::string input_kind;               ///< "sonar" or "sonar+compass"
  std::string name;                     ///< last saved/loaded model name, empty = none
};

/// The database's state (status.store): the file, the session being
/// recorded and whether writing works.
struct StoreStatus {
  std::string file;
  std::optional<std::int64_t> session;
  bool writing_ok = true;
  std::optional<std::string> error;  ///< the last write error, while writing fails
  std::uint64_t committed = 0;
  std::uint64_t dropped = 0;
  std::uint64_t write_failed = 0;
};

/// A request that failed: the error line's code and message.
struct ReplyError {
  proto::ErrorCode code = proto::ErrorCode::internal;
  std::string message;
};

/// A lower layer's error as the protocol sees it: its own code when that is
/// one of `passed` (the protocol codes this call site lets through, e.g. the
/// learner's "no_samples"), `fallback` otherwise; the message is kept. The
/// list is explicit so that a lower layer adding a code that happens to be
/// spelt like a protocol code changes no reply by accident.
[[nodiscard]] inline ReplyError reply_error(const common::Error& e, proto::ErrorCode fallback,
                                            std::initializer_list<proto::ErrorCode> passed = {}) {
  if (const auto code = proto::error_code_from_string(e.code)) {
    for (const proto::ErrorCode p : passed) {
      if (p == *code) return ReplyError{p, e.message};
    }
  }
  return ReplyError{fallback, e.message};
}

/// set_mode, estop, reset: the mode in force after the request.
struct ModeResult {
  std::string mode;
  std::optional<std::string> previous;  ///< set_mode only: the mode it left
};

/// set_learning: the flag and the teaching settings in force.
struct LearningResult {
  bool learning = false;
  TeachingSettings teaching;
  bool perturbation_active = false;  ///< a perturbation was added on the last tick
};

/// model_info, model_reset, model_load: the model object (as status.model).
struct ModelResult {
  ModelSummary model;
};

/// model_save: the file written (and synced).
struct ModelSavedResult {
  std::string path;
  std::size_t units = 0;
};

/// model_consolidate: the refit's figures.
struct ConsolidatedResult {
  std::size_t units = 0;
  std::size_t samples = 0;
  double rmse_before = 0.0;
  double rmse_after = 0.0;
  double width = 0.0;
  double duration_ms = 0.0;  ///< [ms] wall time of the refit
};

/// lockstep: the switch and the tick it took effect at.
struct LockstepResult {
  bool enabled = false;
  std::uint64_t tick = 0;
};

/// odometry_reset, sim_place: the pose set.
struct PoseResult {
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_deg = 0.0;
};

/// sim_noise.
struct NoiseResult {
  double scale = 1.0;
};

/// sim_reseed.
struct SeedResult {
  std::uint64_t seed = 0;
};

/// session_start: the new session and the one it ended, if any.
struct SessionStartedResult {
  std::int64_t session = 0;
  std::optional<std::int64_t> ended;
};

/// session_stop: the session ended.
struct SessionStoppedResult {
  std::int64_t session = 0;
};

/// session_list: one page of sessions, oldest first. The encoder drops the
/// oldest of them when the line would be too long and then says `more`.
struct SessionListResult {
  std::vector<store::SessionInfo> sessions;  ///< without their robot/world/learner JSON
  std::optional<std::int64_t> current;       ///< the session being recorded
  bool more = false;                         ///< older sessions exist beyond this page
};

/// replay: the session being played.
struct ReplayStartedResult {
  std::int64_t session = 0;
  double rate = 1.0;
  std::uint64_t samples = 0;
};

/// replay_stop: the session and how many samples were shown.
struct ReplayStoppedResult {
  std::int64_t session = 0;
  std::uint64_t played = 0;
};

/// retrain: the model written and what it learned from.
struct RetrainResult {
  std::string path;
  std::int64_t model_id = 0;
  std::uint32_t units = 0;
  std::uint64_t observations = 0;
  std::uint64_t skipped = 0;
  std::vector<std::int64_t> trained_on;
  bool loaded = false;  ///< "retrain ... load": the daemon now runs it
};

/// episode_start, episode_end: the episode (started, or ended) and the
/// counts after it. A takeover's trial comes with the correction it began.
struct EpisodeResult {
  EpisodeRecord episode;
  EpisodeCounts counts;
};

/// episode_list: a session's episodes, in start order.
struct EpisodeListResult {
  std::int64_t session = 0;
  std::vector<store::EpisodeRow> episodes;
};

/// Every answer to a request: an error or the result of its type.
using Answer = std::variant<ReplyError, ModeResult, LearningResult, ModelResult, ModelSavedResult, ConsolidatedResult,
                            LockstepResult, PoseResult, NoiseResult, SeedResult, SessionStartedResult,
                            SessionStoppedResult, SessionListResult, ReplayStartedResult, ReplayStoppedResult,
                            RetrainResult, EpisodeResult, EpisodeListResult>;

[[nodiscard]] inline bool is_error(const Answer& a) noexcept { return std::holds_alternative<ReplyError>(a); }

/// Shorthand for an error answer.
[[nodiscard]] inline Answer refuse(proto::ErrorCode code, std::string message) {
  return ReplyError{code, std::move(message)};
}

}  // namespace obms
