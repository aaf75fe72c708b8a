#pragma once
// A HAL backend that plays a logged session back from the sensory-motor
// database: read() returns the frames that were recorded, unchanged (every
// field, frame.t included), paced by store::Replayer at real time, at a rate
// factor, or as fast as possible (rate 0: each read() is the next frame).
// With it obms serves a logged session to monitors as if it were live,
// through the ordinary control loop.
//
// Why a backend and not only a source: the control loop, telemetry, limits
// and modes stay exactly as they are live. What the loop would command is
// accepted and kept (last_command()) but drives nothing; the recorded wheel
// command, operator command, learner output and mode of the tick are in
// current_sample() for obms to publish instead. obms can also use
// store::Replayer directly when it wants samples without a Robot.
//
// read() returns Status::deactivate once the session is played out (the
// last frame stays in `out`), so the owner deactivates the backend.

#include <memory>
#include <optional>
#include <string>

#include "hal/robot.hpp"
#include "store/replay.hpp"

namespace store {

class ReplayRobot final : public hal::Robot {
 public:
  /// Opens session `session` of the database at `db_path` for playback at
  /// `rate` (1 = real time, 0 = as fast as possible). The description is the
  /// one recorded with the session (sessions.robot_json); errors name the
  /// file and session.
  static common::Result<std::unique_ptr<ReplayRobot>> open(const std::string& db_path, store::SessionId session,
                                                           double rate);

  [[nodiscard]] const hal::RobotDescription& description() const noexcept override { return description_; }
  /// The newest recorded frame due at `now` (frames due since the last call
  /// and not returned are counted in skipped()); the previous frame again
  /// when none is due yet; hal::Status::deactivate when the session is over;
  /// Status::error when the database fails (see last_error()).
  [[nodiscard]] hal::Status read(common::Duration now, hal::SensorFrame& out) noexcept override;
  /// Accepted while active and kept in last_command(); drives nothing.
  [[nodiscard]] hal::Status write(const hal::WheelCommand& cmd) noexcept override;
  /// Latches a stop: frames then report estop until reset, as a board would.
  [[nodiscard]] hal::Status emergency_stop() noexcept override;
  [[nodiscard]] hal::Status reset_emergency_stop() noexcept override;

  /// The whole recorded sample behind the last frame returned.
  [[nodiscard]] const std::optional<store::Sample>& current_sample() const noexcept { return current_; }
  /// The session being played.
  [[nodiscard]] const store::SessionInfo& session() const noexcept { return replayer_.session(); }
  /// True once every sample was played.
  [[nodiscard]] bool finished() const noexcept { return finished_; }
  /// Frames that became due but were overtaken by a newer one before read().
  [[nodiscard]] std::uint64_t skipped() const noexcept { return skipped_; }
  /// Frames returned for the first time.
  [[nodiscard]] std::uint64_t played() const noexcept { return replayer_.played() - skipped_; }
  /// The last command the loop wrote (zero before any).
  [[nodiscard]] hal::WheelCommand last_command() const noexcept { return last_command_; }
  /// The database error that made read() return hal::Status::error.
  [[nodiscard]] const std::optional<common::Error>& last_error() const noexcept { return last_error_; }

 protected:
  common::Result<void> on_configure() override { return {}; }
  common::Result<void> on_activate() override;
  common::Result<void> on_deactivate() override;

 private:
  ReplayRobot(hal::RobotDescription description, store::Replayer replayer)
      : description_(std::move(description)), replayer_(std::move(replayer)) {}

  hal::RobotDescription description_;
  store::Replayer replayer_;
  std::optional<store::Sample> current_;
  store::Sample scratch_;
  hal::WheelCommand last_command_;
  std::optional<common::Error> last_error_;
  std::uint64_t skipped_ = 0;
  bool finished_ = false;
  bool estop_ = false;
};

}  // namespace store
