#pragma once
// Judges one run (a demonstration or an autonomous trial) from the
// ground-truth pose and the bumpers, tick by tick:
//   progress  = (furthest arc length reached - start arc length) /
//               (finish arc length - start arc length), in [0, 1], where the
//               start is the route point nearest the start pose and the
//               finish is the route's end (open route) or `laps` laps later
//               (loop). The furthest point only advances while the robot is
//               within `max_route_distance_m` of the route, searching
//               `window_m` ahead, so a robot circling the wrong obstacle of a
//               figure-8 makes no progress.
//   success   = finish reached (within `finish_tolerance_m`) and, for an
//               open route, the robot centre inside the goal circle; with no
//               collision, before `time_limit_s`.
//   collision = a bumper pressed or the emergency stop latched.
//   stuck     = no progress of `stuck_progress_m` for `stuck_s`: ends the run
//               early (it would only time out).
// Pure: no clocks, no I/O.

#include <string>

#include "sim/world.hpp"
#include "tools/experiment/route_track.hpp"

namespace experiment {

/// When a run ends and how it is judged.
struct JudgeOptions {
  double time_limit_s = 60.0;        ///< [s] from the start of the run
  double max_route_distance_m = 0.8; ///< [m] progress counts only this close to the route
  double window_m = 1.5;             ///< [m] how far ahead the progress search looks
  double finish_tolerance_m = 0.25;  ///< [m] the finish counts as reached this close (arc length)
  double stuck_s = 12.0;             ///< [s] no progress for this long ends the run
  double stuck_progress_m = 0.10;    ///< [m] what counts as progress for the stuck rule
  /// Open routes: success needs the robot to stop inside the goal (issue 28;
  /// the person-like operator's runs): still (below stop_speed_m_s) for
  /// stop_s with its centre in the goal circle, having covered the route to
  /// within the goal's radius plus finish_tolerance_m. A robot that comes
  /// to rest anywhere else, after it has moved, ends the run
  /// ("stopped_outside"); one that only drives through the goal does not
  /// succeed. false: entering the goal is success (the paper's judge).
  bool require_stop = false;
  double stop_speed_m_s = 0.02;      ///< [m/s] slower than this counts as still
  double stop_s = 1.0;               ///< [s] still this long counts as stopped
};

/// The outcome of a run so far.
struct Verdict {
  bool done = false;       ///< the run is over
  bool success = false;    ///< reached the finish without collision in time
  bool collision = false;  ///< bumper or emergency stop
  double time_s = 0.0;     ///< [s] since the start of the run
  double progress = 0.0;   ///< [0, 1] fraction of the required route covered
  std::string reason;      ///< "", "goal", "laps", "collision", "timeout", "stuck", "stopped_outside"
  double goal_distance_m = 0.0;  ///< [m] robot centre to the goal's centre at the last update (where it stopped)
};

class TrialJudge {
 public:
  /// `track` must outlive the judge.
  TrialJudge(const RouteTrack& track, sim::Goal goal, JudgeOptions options);
  /// Starts judging a run from `start` at time `t0_s`.
  void reset(const sim::Pose& start, double t0_s) noexcept;
  /// Feeds one tick; returns the verdict (done once, then frozen).
  const Verdict& update(double t_s, const sim::Pose& truth, bool contact) noexcept;
  /// The verdict so far.
  [[nodiscard]] const Verdict& verdict() const noexcept { return verdict_; }
  /// [m] arc lengths of the run's start, furthest point and finish.
  [[nodiscard]] double start_s_m() const noexcept { return start_s_m_; }
  [[nodiscard]] double reached_s_m() const noexcept { return reached_s_m_; }
  [[nodiscard]] double finish_s_m() const noexcept { return finish_s_m_; }
  /// [s] default time limit for a run of `route_m` metres at `speed_m_s`:
  /// twice the driving time plus 10 s.
  [[nodiscard]] static double default_time_limit_s(double route_m, double speed_m_s) noexcept;

 private:
  const RouteTrack* track_;
  sim::Goal goal_;
  JudgeOptions options_;
  double t0_s_ = 0.0;
  double start_s_m_ = 0.0;
  double reached_s_m_ = 0.0;
  double finish_s_m_ = 0.0;
  double last_gain_t_s_ = 0.0;
  double last_gain_s_m_ = 0.0;
  sim::Pose last_pose_{};
  double last_t_s_ = 0.0;
  double still_since_t_s_ = -1.0;  // < 0: moving
  Verdict verdict_;
};

}  // namespace experiment
