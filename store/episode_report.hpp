#pragma once
// The paper's figures from the episodes of a recorded session (issue 29):
// demonstrations and the units after them, the trials and their outcomes,
// the success rate with its 95 % interval, rounds (trials of one and the
// same network), the corrections, each episode's path (the odometry pose of
// its samples) and the network's growth. `obms-store report` prints it; the
// experiment runner can read the same from its own database (its daemon
// records with --db) by calling session_report() and report_json(), so a
// study on the real robot and one in simulation read alike.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "store/reader.hpp"

namespace store {

/// One episode with what its samples show.
struct EpisodeSummary {
  EpisodeRow row;
  int round = -1;                              ///< trials: the round it belongs to (0, 1, ...); -1 otherwise
  double duration_s = 0.0;                     ///< [s] control clock, start to end
  std::vector<std::array<double, 2>> path;     ///< [m] odometry x, y of its samples (at most one per 0.05 m)
};

/// Trials run with one and the same network (nothing learned between them).
struct RoundSummary {
  int round = 0;
  std::uint32_t units = 0;   ///< the network's size during the round
  std::uint32_t trials = 0;
  std::uint32_t successes = 0;
  double success_rate = 0.0;
  std::array<double, 2> interval{0.0, 0.0};  ///< Wilson score interval, 95 %
};

struct SessionReport {
  SessionId session = 0;
  std::uint32_t demos = 0;                  ///< demonstrations kept
  std::uint32_t discarded = 0;              ///< demonstrations and corrections discarded
  std::uint32_t units_after_demos = 0;      ///< after the last kept demonstration before the first trial
  std::uint32_t trials = 0;
  std::uint32_t successes = 0;
  std::uint32_t takeovers = 0;              ///< trials taken over (counted failed)
  std::uint32_t corrections = 0;            ///< corrections kept
  std::uint32_t units = 0;                  ///< the network's size at the end of the session
  double success_rate = 0.0;                ///< over every trial of the session
  std::array<double, 2> interval{0.0, 0.0}; ///< Wilson score interval, 95 %
  std::vector<RoundSummary> rounds;
  std::vector<EpisodeSummary> episodes;     ///< in order
  std::vector<std::array<std::uint64_t, 2>> growth;  ///< [tick, units] at every change of the unit count
};

/// The Wilson score interval for `successes` of `n` at 95 % ({0, 1} for n = 0).
[[nodiscard]] std::array<double, 2> wilson_interval(std::uint32_t successes, std::uint32_t n) noexcept;

/// Reads the session's episodes and samples. Errors: no_session, database errors;
/// a file older than schema 4 has no episodes (an empty report, not an error).
[[nodiscard]] common::Result<SessionReport> session_report(Reader& reader, SessionId session);

/// The report as JSON text (keys as tools/experiment's report where they mean the same).
[[nodiscard]] std::string report_json(const SessionReport& r);
/// The report as plain-text tables.
[[nodiscard]] std::string report_tables(const SessionReport& r);

}  // namespace store
