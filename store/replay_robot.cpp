#include "store/replay_robot.hpp"

#include "store/robot_json.hpp"

namespace store {

common::Result<std::unique_ptr<ReplayRobot>> ReplayRobot::open(const std::string& db_path, store::SessionId session,
                                                               double rate) {
  auto replayer = store::Replayer::open(db_path, session, rate);
  if (!replayer) return std::move(replayer).error();
  auto description = store::robot_from_json(replayer->session().robot_json);
  if (!description) {
    return common::fail(description.error().code, db_path + ": session " + std::to_string(session) + ": " +
                                                      description.error().message);
  }
  return std::unique_ptr<ReplayRobot>(new ReplayRobot(std::move(description).value(), std::move(replayer).value()));
}

hal::Status ReplayRobot::read(common::Duration now, hal::SensorFrame& out) noexcept {
  if (state() == hal::State::unconfigured) return hal::Status::error;
  bool fresh = false;
  try {
    // Take every sample that is due; only the newest is shown.
    while (true) {
      auto r = replayer_.poll(now, scratch_);
      if (!r) {
        last_error_ = std::move(r).error();
        return hal::Status::error;
      }
      if (*r == store::ReplayPoll::finished) finished_ = true;
      if (*r != store::ReplayPoll::sample) break;
      if (fresh) ++skipped_;
      current_ = scratch_;
      fresh = true;
      if (replayer_.rate() == 0.0) break;  // as fast as possible: one per read
    }
  } catch (...) {  // an allocation failure in the reader: report, never throw
    last_error_ = common::fail("replay", "out of memory while reading the session");
    return hal::Status::error;
  }
  if (!current_) return finished_ ? hal::Status::deactivate : hal::Status::ok;
  out = current_->frame;
  out.estop = out.estop || estop_;
  if (finished_ && !fresh) return hal::Status::deactivate;
  return hal::Status::ok;
}

hal::Status ReplayRobot::write(const hal::WheelCommand& cmd) noexcept {
  if (state() != hal::State::active) return hal::Status::error;
  last_command_ = estop_ ? hal::WheelCommand{} : cmd;
  return hal::Status::ok;
}

hal::Status ReplayRobot::emergency_stop() noexcept {
  estop_ = true;
  last_command_ = {};
  return hal::Status::ok;
}

hal::Status ReplayRobot::reset_emergency_stop() noexcept {
  estop_ = false;
  return hal::Status::ok;
}

common::Result<void> ReplayRobot::on_activate() {
  last_command_ = {};
  return {};
}

common::Result<void> ReplayRobot::on_deactivate() {
  last_command_ = {};
  return {};
}

}  // namespace store
