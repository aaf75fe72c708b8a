#pragma once
// Paced playback of a logged session: the source obms uses to serve a
// recorded session to monitors as if it were live, and the core of the
// hal/replay backend. Samples come out exactly as they were recorded (every
// field, including frame.t, the recorded control-clock time); only *when*
// they come out is decided here.
//
// Pacing: the first poll() fixes the origin. At rate r > 0 a sample recorded
// at t_rec is due at origin + (t_rec - t_first) / r on the caller's clock
// (r = 1 real time, 2 twice as fast, 0.5 half speed). At rate 0 ("as fast
// as possible") every poll() yields the next sample.

#include <cstdint>
#include <optional>
#include <string>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "store/reader.hpp"

namespace store {

/// What poll() found.
enum class ReplayPoll : std::uint8_t {
  sample,    ///< `out` holds the next due sample
  not_yet,   ///< the next sample is not due yet
  finished,  ///< every sample has been played
};

class Replayer {
 public:
  /// Opens session `id` of the database at `path` for playback at `rate`
  /// (0 = as fast as possible; negative rates are refused).
  static common::Result<Replayer> open(const std::string& path, SessionId id, double rate);

  /// Yields the next sample if it is due at `now` [caller's clock].
  common::Result<ReplayPoll> poll(common::Duration now, Sample& out);
  /// Caller's clock time at which the next sample is due (none when finished
  /// or before the first poll, or at rate 0).
  [[nodiscard]] std::optional<common::Duration> next_due() const noexcept;

  /// The session being played.
  [[nodiscard]] const SessionInfo& session() const noexcept { return info_; }
  /// Playback rate (0 = as fast as possible).
  [[nodiscard]] double rate() const noexcept { return rate_; }
  /// Samples yielded so far.
  [[nodiscard]] std::uint64_t played() const noexcept { return played_; }

 private:
  Replayer(SessionInfo info, SampleCursor cursor, double rate)
      : info_(std::move(info)), cursor_(std::move(cursor)), rate_(rate) {}
  common::Result<void> fetch();

  SessionInfo info_;
  SampleCursor cursor_;
  double rate_;
  std::optional<Sample> pending_;  // read ahead, not yet yielded
  bool exhausted_ = false;
  std::optional<common::Duration> origin_;  // caller's time of the first poll
  common::Duration first_t_{0};             // recorded time of the first sample
  std::uint64_t played_ = 0;
};

}  // namespace store
