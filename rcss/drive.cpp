#include "rcss/drive.hpp"

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <csignal>

#include "proto/client.hpp"
#include "rcss/terminal.hpp"

namespace rcss {
namespace {

using namespace std::chrono_literals;

std::string field(const proto::Json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

}  // namespace

ClientDriveLink::ClientDriveLink(proto::Client& client) : client_(client), mode_news_after_(client.last_reply_seq()) {}

common::Result<void> ClientDriveLink::send(const WheelCommand& c) {
  auto r = client_.drive(c.left_rad_s, c.right_rad_s);
  if (!r) return std::move(r).error();
  return {};
}

common::Result<void> ClientDriveLink::check(bool& restart_from_neutral) {
  while (auto event = client_.next_event(0ms)) {
    if (event->name == "error") {
      auto e = event->decode_error();
      if (!e) {  // a code newer than this library: still a refusal, passed on as sent
        const proto::Json& b = event->body;
        const proto::Json err = b.contains("error") && b["error"].is_object() ? b["error"] : proto::Json::object();
        const std::string code = field(err, "code");
        return common::fail(code.empty() ? "internal" : code, "obms refused a drive command: " + field(err, "message"));
      }
      if (e->code == proto::ErrorCode::stale_command) continue;  // one dropped duplicate; the next command follows
      // One command the link held too long: dropped, and the next one, 50 ms
      // later, is fresh; the deadman covers a longer hold-up.
      if (e->code == proto::ErrorCode::late_command) continue;
      if (e->code == proto::ErrorCode::neutral_required) {
        // obms latched a stop (deadman, say) before this command arrived:
        // it was refused, not applied. Start again from neutral.
        restart_from_neutral = true;
        continue;
      }
      return common::fail(std::string(proto::to_string(e->code)), "obms refused a drive command: " + e->message);
    }
    auto typed = event->decode_event();
    if (!typed) continue;  // an event this rcss does not know (a newer obms): not a reason to stop
    if (const auto* lost = std::get_if<proto::LeaseLostEvent>(&*typed)) {
      if (lost->reason == "timed_out") {
        return common::fail("lease_lost", "obms released the operator lease: nothing from rcss reached it for "
                                          "holder_silence_timeout_s (the link stalled); the drive ended");
      }
      const std::string by = lost->by ? " by '" + lost->by->name + "'" : std::string();
      return common::fail("lease_lost", "the operator lease was taken" + by + "; the drive ended");
    }
    if (const auto* mode = std::get_if<proto::ModeEvent>(&*typed)) {
      // Sent before the reply that set the mode: history, unless it is a
      // stop (obms may fold "teleop, then estop" into one event sent before
      // that reply; an estop before set_mode would have refused it).
      if (event->seq <= mode_news_after_ && mode->mode != "estop" && mode->mode != "fault") continue;
      if (!client_.welcome().takes_drive(mode->mode)) {
        std::string hint;
        if (mode->mode == "estop" || mode->mode == "fault") hint = "; run: rcss reset";
        return common::fail("robot_stopped", "obms switched to " + mode->mode + " (reason " + mode->reason +
                                                 "); the drive ended" + hint);
      }
    } else if (std::holds_alternative<proto::DeadmanEvent>(*typed)) {
      restart_from_neutral = true;
    } else if (const auto* fault = std::get_if<proto::FaultEvent>(&*typed)) {
      return common::fail("robot_stopped", "obms reports a HAL fault: " + fault->message);
    } else if (const auto* down = std::get_if<proto::ShutdownEvent>(&*typed)) {
      return common::fail("disconnected", "obms is shutting down (" + down->reason +
                                              "); the drive ended (rcss does not reconnect a drive)");
    }
  }
  if (!client_.connected()) {
    auto why = client_.disconnect_reason();
    common::Error e = why ? *why : common::Error{"disconnected", "connection to obms lost"};
    if (e.code != "disconnected") e.code = "disconnected";
    e.message += "; the drive ended (the robot stops by itself; rcss does not reconnect a drive)";
    return e;
  }
  return {};
}

SourceStatus ScriptedSource::service(common::Duration now) {
  if (!end_) end_ = now + duration_;
  return now >= *end_ ? SourceStatus::done : SourceStatus::running;
}

WheelCommand ScriptedSource::desired(common::Duration /*now*/) { return command_; }

DriveOutcome run_drive(CommandSource& source, DriveLink& link, const common::Clock& clock,
                       const DriveLoopSettings& settings, SignalWatch* signals) {
  CommandScheduler scheduler(settings.schedule);
  DriveOutcome out;
  const auto send = [&](const WheelCommand& c) {
    auto r = link.send(c);
    if (!r) {
      if (!out.error) out.error = std::move(r).error();
      return false;
    }
    ++out.commands_sent;
    out.stop_sent = c.is_zero();
    return true;
  };
  bool neutral_pending = true;  // the daemon moves only after a neutral command
  common::Duration last_show = clock.now() - 1s;

  for (;;) {
    const common::Duration now = clock.now();
    if (signals != nullptr) {
      if (const int sig = signals->take(); sig != 0) {
        if (!send(WheelCommand{})) return out;
        if (sig == SIGTSTP) {
          source.before_suspend();
          signals->suspend_self();
          source.after_resume();
          source.require_fresh_input();
          scheduler.reset();
          neutral_pending = true;
          continue;
        }
        out.signal = sig;
        return out;
      }
    }

    const SourceStatus status = source.service(now);
    if (status == SourceStatus::device_lost) {
      send(WheelCommand{});
      out.error = common::fail("joystick", source.loss_reason() + (out.stop_sent ? "; stop sent" : ""));
      return out;
    }
    if (status == SourceStatus::done) {
      send(WheelCommand{});
      return out;
    }

    bool restart = false;
    if (auto r = link.check(restart); !r) {
      // Lease gone, link gone or robot stopped: the daemon has zeroed the
      // wheels already and would refuse a command from us.
      out.error = std::move(r).error();
      return out;
    }
    if (restart) {
      source.require_fresh_input();
      scheduler.reset();
      neutral_pending = true;
    }

    const WheelCommand wanted = neutral_pending ? WheelCommand{} : source.desired(now);
    if (auto command = scheduler.poll(now, wanted)) {
      if (!send(*command)) return out;
      neutral_pending = false;
    }
    if (now - last_show >= 100ms) {
      source.show(scheduler.last_sent().value_or(WheelCommand{}));
      last_show = now;
    }

    // Wait for input, a signal, the next send, or at most 50 ms so daemon
    // events are noticed promptly.
    common::Duration wake = std::min(scheduler.next_due(), clock.now() + common::Duration(50ms));
    if (auto d = source.deadline()) wake = std::min(wake, *d);
    const auto wait = std::chrono::ceil<std::chrono::milliseconds>(wake - clock.now());
    pollfd fds[2];
    nfds_t n = 0;
    if (source.fd() >= 0) fds[n++] = pollfd{source.fd(), POLLIN, 0};
    if (signals != nullptr) fds[n++] = pollfd{signals->fd(), POLLIN, 0};
    (void)::poll(fds, n, static_cast<int>(std::max<std::int64_t>(0, wait.count())));
  }
}

}  // namespace rcss
