#pragma once
// The drive loop: one command source (scripted, joystick, keyboard) feeds a
// CommandScheduler that sends `drive` at a fixed rate. It always starts with
// a neutral (0, 0) command (the daemon's neutral-first rule), and on every
// exit path it sends stop when it still can: the source quits or its time is
// up, the joystick is lost (EOF, ENODEV), a signal arrives (SIGINT, SIGTERM,
// SIGHUP, SIGQUIT; SIGTSTP stops the robot before suspending). When the link
// drops or the lease is taken the loop ends and never reconnects: the
// operator must act again.

#include <memory>
#include <optional>
#include <string>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "rcss/command_scheduler.hpp"
#include "rcss/teleop_mapping.hpp"

namespace proto {
class Client;
}

namespace rcss {

class SignalWatch;

/// What the daemon side of a drive needs: implemented over proto::Client by
/// ClientDriveLink; tests may stand in at this interface.
class DriveLink {
 public:
  virtual ~DriveLink() = default;
  /// Sends one wheel command (no reply expected); an error = the link is gone.
  virtual common::Result<void> send(const WheelCommand& command) = 0;
  /// Checks what the daemon said since the last call. Returns an error that
  /// ends the drive (lease lost, link lost, robot stopped, command refused);
  /// sets `restart_from_neutral` when the daemon zeroed the wheels on its
  /// own (deadman) and motion must start again from neutral.
  virtual common::Result<void> check(bool& restart_from_neutral) = 0;
};

/// The proto::Client behind a DriveLink. A mode change away from the
/// driving mode, estop, fault and lease_lost end the drive.
class ClientDriveLink final : public DriveLink {
 public:
  /// Mode events the server sent before the latest reply this client got
  /// (the `status` or `set_mode` that put the robot in the drive mode) are
  /// history, not news: a takeover's own "teleop -> idle (operator_lost)"
  /// arrives before the new holder's `set_mode teleop` is answered, and must
  /// not end the drive it starts (issue 26, bug 1).
  explicit ClientDriveLink(proto::Client& client);
  common::Result<void> send(const WheelCommand& command) override;
  common::Result<void> check(bool& restart_from_neutral) override;

 private:
  proto::Client& client_;
  std::uint64_t mode_news_after_;
};

/// Outcome of a source's service() call.
enum class SourceStatus { running, done, device_lost };

/// Where wheel commands come from.
class CommandSource {
 public:
  virtual ~CommandSource() = default;
  /// A descriptor to wait on for input, or -1 (time-driven source).
  [[nodiscard]] virtual int fd() const noexcept = 0;
  /// Consumes input available now (never blocks).
  virtual SourceStatus service(common::Duration now) = 0;
  /// The command wanted now.
  [[nodiscard]] virtual WheelCommand desired(common::Duration now) = 0;
  /// Forget operator input in force: after a suspend or the daemon's deadman.
  virtual void require_fresh_input() = 0;
  /// A time by which the loop must call service() again, if any.
  [[nodiscard]] virtual std::optional<common::Duration> deadline() const { return std::nullopt; }
  /// What was lost, for the error line ("joystick /dev/input/js0: end of file").
  [[nodiscard]] virtual std::string loss_reason() const { return {}; }
  /// Called about every 100 ms with the last command sent (keyboard status line).
  virtual void show(const WheelCommand& /*sent*/) {}
  /// Called before the process suspends itself (SIGTSTP), after stop was sent.
  virtual void before_suspend() {}
  /// Called when the process continues after a suspend.
  virtual void after_resume() {}
};

/// A fixed command for a duration, then done.
class ScriptedSource final : public CommandSource {
 public:
  /// Starts counting at the first service() call.
  ScriptedSource(const WheelCommand& command, common::Duration duration) noexcept
      : command_(command), duration_(duration) {}
  [[nodiscard]] int fd() const noexcept override { return -1; }
  SourceStatus service(common::Duration now) override;
  [[nodiscard]] WheelCommand desired(common::Duration now) override;
  void require_fresh_input() override {}
  [[nodiscard]] std::optional<common::Duration> deadline() const override { return end_; }

 private:
  WheelCommand command_;
  common::Duration duration_;
  std::optional<common::Duration> end_;
};

/// Why a drive ended (the caller turns it into a message and exit status).
struct DriveOutcome {
  std::optional<common::Error> error;  ///< nullopt = finished normally
  int signal = 0;                      ///< the terminating signal to re-raise, 0 = none
  std::uint64_t commands_sent = 0;     ///< drive commands sent
  bool stop_sent = false;              ///< the last command sent was (0, 0)
};

/// Drive-loop settings.
struct DriveLoopSettings {
  ScheduleSettings schedule;  ///< resend period and minimum interval
};

/// Runs the loop until the source is done, the device or the link is lost,
/// or a signal arrives. `signals` may be null (no signal handling). The
/// clock must be a real one (the loop waits in poll(2)).
DriveOutcome run_drive(CommandSource& source, DriveLink& link, const common::Clock& clock,
                       const DriveLoopSettings& settings, SignalWatch* signals);

}  // namespace rcss
