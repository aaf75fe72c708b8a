#pragma once
// How long a stamped message spent on the link beyond its fastest recent
// trip (PROTOCOL.md section 6, "Late commands"; issue 15). A drive carries
// seq but no time, so a burst of commands held up on a congested link used
// to move the robot as if it were fresh. A client may stamp `drive` and
// `ping` with `sent_ms`, its own monotonic clock. The two clocks are not
// synchronised, so the one-way delay itself is unknown; what is known is
//   offset = received - sent = delay + (clock difference).
// The lowest offset seen is the fastest trip; a message's offset above it is
// how much longer it was on the way than that trip. The baseline may rise
// by kBaselineRise per second of our clock, so that the drift between two
// unsynchronised clocks (tens of ppm) does not slowly age every command.
//
// Pure: the caller passes the receive time (obms/net reads it from the link
// clock when the bytes arrive), so unit tests need no clock at all.

#include "common/clock.hpp"

namespace obms {

class TransitDelay {
 public:
  /// [ms of baseline per ms of our clock] the baseline may rise: follows
  /// clock drift up to 1000 ppm (PC crystals are within about 100 ppm), and
  /// lets a link that stays slower become the new normal (0.3 s in 300 s).
  static constexpr double kBaselineRise = 1e-3;

  /// Learns from a message stamped `sent_ms` [ms, the client's clock] that
  /// arrived at `received` [our link clock]. Returns how much longer it was
  /// on the way than the fastest recent trip [s], >= 0; the first message
  /// seen is the baseline (0).
  [[nodiscard]] double observe(double sent_ms, common::Duration received) noexcept;

 private:
  bool seen_ = false;
  double baseline_ms_ = 0.0;       // [ms] lowest (received - sent), risen by kBaselineRise
  double last_received_ms_ = 0.0;  // [ms] our clock at the last observation
};

}  // namespace obms
