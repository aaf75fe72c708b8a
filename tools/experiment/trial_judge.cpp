#include "tools/experiment/trial_judge.hpp"

#include <algorithm>

namespace experiment {

TrialJudge::TrialJudge(const RouteTrack& track, sim::Goal goal, JudgeOptions options)
    : track_(&track), goal_(goal), options_(options) {}

double TrialJudge::default_time_limit_s(double route_m, double speed_m_s) noexcept {
  return 2.0 * route_m / std::max(speed_m_s, 0.05) + 10.0;
}

void TrialJudge::reset(const sim::Pose& start, double t0_s) noexcept {
  t0_s_ = t0_s;
  start_s_m_ = track_->start_s(start);
  reached_s_m_ = start_s_m_;
  finish_s_m_ = track_->finish_s(start_s_m_);
  last_gain_t_s_ = t0_s;
  last_gain_s_m_ = start_s_m_;
  last_pose_ = start;
  last_t_s_ = t0_s;
  still_since_t_s_ = -1.0;
  verdict_ = Verdict{};
  verdict_.goal_distance_m = sim::norm(sim::Vec2{start.x_m, start.y_m} - goal_.centre);
}

const Verdict& TrialJudge::update(double t_s, const sim::Pose& truth, bool contact) noexcept {
  if (verdict_.done) return verdict_;
  verdict_.time_s = t_s - t0_s_;
  const sim::Vec2 p{truth.x_m, truth.y_m};
  const Projection proj = track_->project(p, reached_s_m_, reached_s_m_ + options_.window_m);
  if (proj.distance_m <= options_.max_route_distance_m) reached_s_m_ = std::max(reached_s_m_, proj.s_m);
  const double required = finish_s_m_ - start_s_m_;
  verdict_.progress = required > 0.0 ? std::clamp((reached_s_m_ - start_s_m_) / required, 0.0, 1.0) : 1.0;

  if (reached_s_m_ - last_gain_s_m_ >= options_.stuck_progress_m) {
    last_gain_s_m_ = reached_s_m_;
    last_gain_t_s_ = t_s;
  }
  verdict_.goal_distance_m = sim::norm(p - goal_.centre);
  const bool at_finish = reached_s_m_ >= finish_s_m_ - options_.finish_tolerance_m;
  const bool in_goal = track_->closed() || verdict_.goal_distance_m <= goal_.radius_m;
  const bool arrive_and_stop = options_.require_stop && !track_->closed();
  bool stopped = false;
  if (arrive_and_stop && t_s > last_t_s_) {
    const double speed = std::hypot(truth.x_m - last_pose_.x_m, truth.y_m - last_pose_.y_m) / (t_s - last_t_s_);
    if (speed >= options_.stop_speed_m_s) still_since_t_s_ = -1.0;
    else if (still_since_t_s_ < 0.0) still_since_t_s_ = last_t_s_;
    stopped = still_since_t_s_ >= 0.0 && t_s - still_since_t_s_ >= options_.stop_s - 1e-9;
  }
  last_pose_ = truth;
  last_t_s_ = t_s;
  const bool near_finish = reached_s_m_ >= finish_s_m_ - goal_.radius_m - options_.finish_tolerance_m;
  const bool moved = reached_s_m_ - start_s_m_ >= options_.stuck_progress_m;
  if (contact) {
    verdict_.done = true;
    verdict_.collision = true;
    verdict_.reason = "collision";
  } else if (arrive_and_stop) {
    if (stopped && in_goal && near_finish) {
      verdict_.done = true;
      verdict_.success = true;
      verdict_.progress = 1.0;
      verdict_.reason = "goal";
    } else if (stopped && moved) {
      verdict_.done = true;
      verdict_.reason = "stopped_outside";
    } else if (verdict_.time_s >= options_.time_limit_s) {
      verdict_.done = true;
      verdict_.reason = "timeout";
    } else if (t_s - last_gain_t_s_ >= options_.stuck_s && !in_goal) {
      verdict_.done = true;
      verdict_.reason = "stuck";
    }
  } else if (at_finish && in_goal) {
    verdict_.done = true;
    verdict_.success = true;
    verdict_.progress = 1.0;
    verdict_.reason = track_->closed() ? "laps" : "goal";
  } else if (verdict_.time_s >= options_.time_limit_s) {
    verdict_.done = true;
    verdict_.reason = "timeout";
  } else if (t_s - last_gain_t_s_ >= options_.stuck_s) {
    verdict_.done = true;
    verdict_.reason = "stuck";
  }
  return verdict_;
}

}  // namespace experiment
