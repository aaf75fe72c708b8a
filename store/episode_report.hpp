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
  SessionId session = 0;                    ///< the (first) session reported
  std::vector<SessionId> sessions;          ///< every session reported, in order (one, or a study's several)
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

/// One study recorded over several sessions (an `experiment` run restarts
/// obms after a trial ends against a wall, and every start is a session):
/// their episodes in order, counted as one; the growth's ticks continue
/// from one session to the next (each session's ticks offset by the last
/// tick of the sessions before it). Errors: as session_report, naming the
/// session; an empty list is no_session.
[[nodiscard]] common::Result<SessionReport> session_report(Reader& reader, const std::vector<SessionId>& sessions);

/// The counts and rounds of r.episodes (their rows; paths, growth and units
/// are left as they are): the one definition of a demonstration kept, a
/// trial, a round and a correction that `obms-store report` and the
/// experiment runner (its own bookkeeping of the episodes it ran) share.
void count_episodes(SessionReport& r);

/// The counts and rounds alone as one line of JSON (the keys of
/// report_json() without "trials", "runs" and "growth").
[[nodiscard]] std::string report_summary_json(const SessionReport& r);

/// The report as JSON text (keys as tools/experiment's report where they mean the same).
[[nodiscard]] std::string report_json(const SessionReport& r);
/// The figures' data, for tools/plots/episodes.py: into `dir` (created when
/// missing) `paths.csv` (`episode,kind,outcome,round,point,x_m,y_m`: every
/// episode's path, the odometry pose [m] of its samples at most one per
/// 0.05 m; outcome empty while open, round -1 except for trials),
/// `growth.csv` (`tick,units`: every change of the network's size) and
/// `report.json` (report_json()). Each file is written whole or not at all
/// (a temporary file renamed). Errors: io, naming the file.
[[nodiscard]] common::Result<void> write_report_data(const SessionReport& r, const std::string& dir);

/// The report as plain-text tables.
[[nodiscard]] std::string report_tables(const SessionReport& r);

}  // namespace store
