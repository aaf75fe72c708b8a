#pragma once
// Replay (PROTOCOL.md section 11.2): a logged session shown to monitors as
// live telemetry, paced by store::Replayer, while the real robot stands
// still (wheels at zero, drive refused). It is entered by the replay request,
// never by set_mode: the worker opens the session first (prepare()), so the
// control thread only steps a cursor that is already open.
//
// The replay ends when the session is played out, on replay_stop or set_mode
// idle, on any stop of the real robot, or when the operator leaves; each end
// is announced once with a replay_end event.

#include <functional>
#include <memory>

#include "obms/modes/mode.hpp"
#include "proto/messages.hpp"
#include "store/replay.hpp"

namespace obms {

class ReplayMode final : public Mode {
 public:
  /// `announce` receives the replay_end event (called on the control thread).
  explicit ReplayMode(std::function<void(proto::ServerEvent)> announce) : announce_(std::move(announce)) {}

  /// The session to play on the next enter() (control thread).
  void prepare(std::shared_ptr<store::Replayer> replayer) noexcept { prepared_ = std::move(replayer); }
  /// The replay being shown, if any.
  [[nodiscard]] const store::Replayer* replayer() const noexcept { return replayer_.get(); }
  /// Samples shown so far.
  [[nodiscard]] std::uint64_t played() const noexcept { return replayer_ ? replayer_->played() : 0; }

  [[nodiscard]] std::string_view name() const noexcept override { return "replay"; }
  common::Result<void> enter(Learner& learner) override;
  void step(TickContext& ctx, StepResult& out) noexcept override;
  void exit(ModeReason why) noexcept override;
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::none; }
  [[nodiscard]] bool moves() const noexcept override { return false; }
  [[nodiscard]] bool needs_operator() const noexcept override { return true; }
  [[nodiscard]] bool selectable() const noexcept override { return false; }
  void annotate(Snapshot& snapshot) const noexcept override;

 private:
  std::function<void(proto::ServerEvent)> announce_;
  std::shared_ptr<store::Replayer> prepared_;
  std::shared_ptr<store::Replayer> replayer_;
  store::Sample shown_;        // the sample on screen
  bool has_shown_ = false;
  const char* end_reason_ = nullptr;  // set when the replay ends itself
};

}  // namespace obms
