#pragma once
// Episodes (PROTOCOL.md section 7.2, issue 29): the stretches a session is
// cut into by the paper's procedure, each with a kind that carries its rule,
// so that an operator cannot get them wrong:
//   demonstration  teleop,             learning on
//   trial          autonomous,         learning off
//   correction     teleop/autonomous,  learning on   (the rest of a trial the
//                                                     operator took over; the
//                                                     trial counts as failed)
//   reset          teleop,             learning off  (driving back to a start)
// Plain values only: the Supervisor owns the open episode and applies the
// rules (obms/control/supervisor_episodes.cpp); the Snapshot carries a copy.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "hal/robot.hpp"

namespace obms {

enum class EpisodeKind : std::uint8_t { demonstration, trial, correction, reset };
enum class EpisodeOutcome : std::uint8_t { success, failure, aborted };

/// Wire names ("demonstration", ..., "success", ...).
[[nodiscard]] constexpr std::string_view to_string(EpisodeKind k) noexcept {
  switch (k) {
    case EpisodeKind::demonstration: return "demonstration";
    case EpisodeKind::trial: return "trial";
    case EpisodeKind::correction: return "correction";
    case EpisodeKind::reset: return "reset";
  }
  return "demonstration";
}
[[nodiscard]] constexpr std::string_view to_string(EpisodeOutcome o) noexcept {
  switch (o) {
    case EpisodeOutcome::success: return "success";
    case EpisodeOutcome::failure: return "failure";
    case EpisodeOutcome::aborted: return "aborted";
  }
  return "aborted";
}
/// The kinds episode_start accepts (a correction only comes from a takeover).
[[nodiscard]] constexpr std::optional<EpisodeKind> startable_kind(std::string_view s) noexcept {
  if (s == "demonstration") return EpisodeKind::demonstration;
  if (s == "trial") return EpisodeKind::trial;
  if (s == "reset") return EpisodeKind::reset;
  return std::nullopt;
}
[[nodiscard]] constexpr std::optional<EpisodeOutcome> outcome_of(std::string_view s) noexcept {
  if (s == "success") return EpisodeOutcome::success;
  if (s == "failure") return EpisodeOutcome::failure;
  if (s == "aborted") return EpisodeOutcome::aborted;
  return std::nullopt;
}
/// The kind's learning flag: what the network learns from.
[[nodiscard]] constexpr bool learns(EpisodeKind k) noexcept {
  return k == EpisodeKind::demonstration || k == EpisodeKind::correction;
}

/// One episode as the Snapshot, replies and events show it.
struct EpisodeRecord {
  std::int64_t id = 0;                 ///< 0 = none (the store's episodes.id with a database)
  EpisodeKind kind = EpisodeKind::demonstration;
  std::optional<std::int64_t> parent;  ///< correction: the trial it took over
  std::uint64_t start_tick = 0;        ///< first tick of the episode
  std::optional<std::uint64_t> end_tick;  ///< last tick, once ended
  std::optional<hal::Pose2D> start_pose;  ///< odometry at the start
  std::uint32_t units_start = 0;
  std::uint32_t units_end = 0;         ///< once ended (after the undo, when discarded)
  std::optional<EpisodeOutcome> outcome;  ///< once ended
  std::string reason;                  ///< why it ended: "operator" (episode_end) unless given, "takeover"
  std::string note;                    ///< free text of the start and the end
  bool discarded = false;
};

/// The open episode as the Snapshot carries it (a flat value).
struct OpenEpisode {
  std::int64_t id = 0;  ///< 0 = none open
  EpisodeKind kind = EpisodeKind::demonstration;
  std::int64_t parent = 0;  ///< correction: the trial it took over, else 0
  std::uint64_t start_tick = 0;
};

/// Episodes ended since obms started (status.episodes, rcss teach).
struct EpisodeCounts {
  std::uint32_t demonstrations = 0;  ///< ended and kept
  std::uint32_t discarded = 0;       ///< demonstrations and corrections ended with discard
  std::uint32_t trials = 0;          ///< ended (taken over included)
  std::uint32_t successes = 0;       ///< trials ended with success
  std::uint32_t takeovers = 0;       ///< trials turned into corrections
  std::uint32_t corrections = 0;     ///< ended and kept
  std::uint32_t resets = 0;          ///< ended
};

}  // namespace obms
