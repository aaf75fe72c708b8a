#pragma once
// The live view of `rcss monitor`: a frame rendered from the latest
// telemetry (pure function, so tests check it), the reconnection backoff,
// and the loop that subscribes, redraws in place and reconnects.

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "proto/messages.hpp"
#include "rcss/link.hpp"

namespace rcss {

/// Everything one frame shows.
struct MonitorFrame {
  std::string address;                      ///< HOST:PORT
  bool link_up = false;                     ///< connected now
  std::string link_note;                    ///< why the link is down / when it retries
  std::optional<double> latency_s;          ///< last ping round trip [s]
  std::optional<proto::Telemetry> telemetry;  ///< latest telemetry
  std::vector<double> sonar_angles_deg;     ///< from welcome.robot
  std::vector<double> sonar_max_m;          ///< bar full scale per sonar [m]
  std::uint64_t received = 0;               ///< telemetry messages so far
  std::string keys;                         ///< the key line when keys are read ("" = none)
  std::string key_note;                     ///< what the last key did (an estop's reply or refusal)
};

/// The frame as text: with `ansi`, each line is cleared to its end and the
/// cursor starts at home, so repeated frames redraw in place.
[[nodiscard]] std::string render_frame(const MonitorFrame& frame, bool ansi);

/// One sonar bar: `width` cells, filled in proportion to range/max.
[[nodiscard]] std::string sonar_bar(double range_m, double max_m, int width);

/// Exponential backoff: initial, doubled after each failure, capped.
class Backoff {
 public:
  Backoff(common::Duration initial, common::Duration max) noexcept : initial_(initial), max_(max), next_(initial) {}
  /// The wait before the next attempt; doubles the one after it.
  common::Duration next() noexcept;
  /// Back to the initial wait (after a successful connection).
  void reset() noexcept { next_ = initial_; }

 private:
  common::Duration initial_;
  common::Duration max_;
  common::Duration next_;
};

/// `rcss monitor` options.
struct MonitorOptions {
  LinkSettings link;                 ///< where and as whom
  double telemetry_hz = 10.0;        ///< rate asked for
  bool json = false;                 ///< NDJSON telemetry on stdout instead of the view
  std::optional<std::uint64_t> count;  ///< stop after this many telemetry messages
  double reconnect_initial_s = 0.5;  ///< backoff start [s]
  double reconnect_max_s = 10.0;     ///< backoff cap [s]
  /// Read keys from this terminal (raw mode while the view runs): `e` sends
  /// `estop` (a monitor's is accepted unless [server] monitor_may_estop is
  /// false), `q`/Ctrl-C/Ctrl-D quit. -1 = no keys (e.g. --json, no terminal).
  int keys_fd = -1;
};

/// Runs the monitor until --count is reached or a terminating signal
/// arrives; reconnects with backoff when the link drops. An error on the
/// first connection that retrying cannot fix (refused token, bad version,
/// bad address) is returned at once. Returns the signal number in
/// `signal_out` when one ended it.
common::Result<void> run_monitor(const MonitorOptions& options, const EnvLookup& env, std::FILE* out,
                                 int& signal_out);

}  // namespace rcss
