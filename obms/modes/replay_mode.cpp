#include "obms/modes/replay_mode.hpp"

#include <spdlog/spdlog.h>

#include "proto/messages.hpp"
#include "store/codec.hpp"

namespace obms {

namespace {

// The replay_end event's reason for a mode change that ended the replay.
const char* end_reason(ModeReason why) noexcept {
  switch (why) {
    case ModeReason::bumper:
    case ModeReason::estop_request:
    case ModeReason::board_estop: return "estop";
    case ModeReason::hal_fault: return "fault";
    case ModeReason::operator_lost: return "operator_lost";
    case ModeReason::store_fault: return "store_fault";
    default: return "stopped";
  }
}

}  // namespace

common::Result<void> ReplayMode::enter(Learner&) {
  if (!prepared_) {
    return common::fail("illegal_transition", "replay is entered with the replay request (it opens the session), "
                                              "not with set_mode");
  }
  replayer_ = std::move(prepared_);
  prepared_.reset();
  has_shown_ = false;
  end_reason_ = nullptr;
  return {};
}

void ReplayMode::step(TickContext& ctx, StepResult& out) noexcept {
  out.target = {};
  if (!replayer_) return;
  // The newest sample due now; the one shown stays on screen until then.
  bool got = false;
  for (;;) {
    auto p = replayer_->poll(ctx.now, shown_);
    if (!p) {
      spdlog::error("replay of session {}: {}", replayer_->session().id, p.error().message);
      end_reason_ = "store_fault";
      out.finished = true;
      out.finished_reason = ModeReason::replay_end;
      return;
    }
    if (*p == store::ReplayPoll::sample) {
      got = has_shown_ = true;
      if (replayer_->rate() == 0.0) return;  // as fast as possible: one sample per tick
      continue;
    }
    // not_yet, or finished right after a sample shown this tick: that last
    // sample gets its tick on screen, and the replay ends on the next one.
    if (*p == store::ReplayPoll::not_yet || got) return;
    end_reason_ = "finished";
    out.finished = true;
    out.finished_reason = ModeReason::replay_end;
    return;
  }
}

void ReplayMode::exit(ModeReason why) noexcept {
  if (!replayer_) return;
  const char* reason = end_reason_ != nullptr ? end_reason_ : end_reason(why);
  const auto session = replayer_->session().id;
  const auto played = replayer_->played();
  spdlog::info("replay of session {} ended ({}, {} samples played)", session, reason, played);
  replayer_.reset();
  has_shown_ = false;
  try {
    if (announce_) {
      announce_(proto::ReplayEndEvent{static_cast<std::uint64_t>(session), played, reason});
    }
  } catch (const std::exception& e) {
    spdlog::error("replay_end event: {}", e.what());
  }
}

void ReplayMode::annotate(Snapshot& snap) const noexcept {
  if (!replayer_ || !has_shown_) return;
  const store::Sample& s = shown_;
  snap.learning = s.learning;
  snap.frame = s.frame;
  snap.pose = s.pose;  // the recorded estimate, not the live robot's
  snap.wheel_cmd = s.wheel_cmd;
  snap.operator_cmd = s.operator_cmd;
  snap.learner_out = s.learner_out_rad_s;
  snap.units = s.units;
  snap.intervention = false;
  snap.replay.active = true;
  snap.replay.session = replayer_->session().id;
  snap.replay.tick = s.tick;
  snap.replay.t = s.frame.t;
  snap.replay.mode.set(store::codec::mode_view(s.mode));
  snap.replay.rate = replayer_->rate();
  snap.replay.played = replayer_->played();
  snap.replay.samples = replayer_->session().sample_count;
}

}  // namespace obms
