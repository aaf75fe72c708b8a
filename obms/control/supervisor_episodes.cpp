// The Supervisor's episodes (obms/control/episodes.hpp, PROTOCOL.md section
// 7.2): episode_start and episode_end, the takeover of a trial, and what an
// open episode forbids. The kind's rule (its mode and learning flag) is
// applied here and nowhere else, so a client cannot record a
// "demonstration" that learned nothing or a "trial" that learned.

#include <spdlog/spdlog.h>

#include "obms/control/recording.hpp"
#include "obms/control/supervisor.hpp"

namespace obms {

namespace {

using Code = proto::ErrorCode;

Outcome episode_refusal(Code code, std::string message) { return Answer{ReplyError{code, std::move(message)}}; }

/// The modes an episode of this kind runs in ("idle" pauses any of them).
bool mode_allowed(EpisodeKind kind, std::string_view mode) {
  if (mode == "idle") return true;
  switch (kind) {
    case EpisodeKind::demonstration:
    case EpisodeKind::reset: return mode == "teleop";
    case EpisodeKind::trial: return mode == "autonomous";
    case EpisodeKind::correction: return mode == "teleop" || mode == "autonomous";
  }
  return false;
}

const char* episode_mode_of(EpisodeKind kind) { return kind == EpisodeKind::trial ? "autonomous" : "teleop"; }

std::string describe_episode(const EpisodeRecord& e) {
  return "episode " + std::to_string(e.id) + " (" + std::string(to_string(e.kind)) + ")";
}

}  // namespace

std::optional<ReplyError> Supervisor::episode_forbids(const Command& c) const {
  if (!episode_) return std::nullopt;
  const EpisodeRecord& e = *episode_;
  if (const auto* m = std::get_if<SetModeCmd>(&c)) {
    const bool takeover = e.kind == EpisodeKind::trial && m->mode == "teleop";
    if (takeover || mode_allowed(e.kind, m->mode)) return std::nullopt;
    return ReplyError{Code::illegal_transition, "set_mode " + m->mode + ": " + describe_episode(e) + " runs in " +
                                                    episode_mode_of(e.kind) + " (or idle); end it with episode_end first"};
  }
  if (const auto* l = std::get_if<SetLearningCmd>(&c)) {
    if (l->on == learns(e.kind)) return std::nullopt;
    return ReplyError{Code::illegal_transition, std::string("set_learning: ") + describe_episode(e) + " has learning " +
                                                    (learns(e.kind) ? "on" : "off") +
                                                    " by its kind; end it with episode_end first"};
  }
  if (std::holds_alternative<ModelResetCmd>(c) || std::holds_alternative<ModelLoadCmd>(c)) {
    return ReplyError{Code::illegal_transition, std::string(command_name(c)) + ": would replace the network during " +
                                                    describe_episode(e) + "; end it with episode_end first"};
  }
  return std::nullopt;
}

common::Result<EpisodeRecord> Supervisor::open_episode(EpisodeKind kind, std::optional<std::int64_t> parent,
                                                       std::string note, std::string operator_name) {
  EpisodeRecord e;
  e.kind = kind;
  e.parent = parent;
  // Requests run between ticks: the next tick is the episode's first.
  e.start_tick = snapshot_.tick + 1;
  e.start_pose = snapshot_.pose;
  e.units_start = static_cast<std::uint32_t>(learner_.units());
  e.note = std::move(note);
  if (recording_ != nullptr) {
    store::EpisodeStart row{std::string(to_string(kind)), parent, operator_name, e.note, e.start_tick,
                            clock_.now(), e.start_pose, e.units_start};
    auto id = recording_->episode_begun(std::move(row));
    if (!id) return id.error();
    e.id = *id;
  } else {
    e.id = next_local_episode_++;
  }
  // The state a discard returns to: the whole network (units, weights,
  // kept samples, observation count), copied before the first tick learns.
  if (learns(kind)) {
    episode_start_model_ = learner_.model();
  } else {
    episode_start_model_.reset();
  }
  learning_ = learns(kind);
  episode_operator_ = std::move(operator_name);
  episode_ = e;
  snapshot_.episode = OpenEpisode{e.id, kind, parent.value_or(0), e.start_tick};
  spdlog::info("{} started at tick {}", describe_episode(e), e.start_tick);
  announce_episode(e, false);
  return e;
}

common::Result<EpisodeRecord> Supervisor::close_episode(EpisodeOutcome outcome, std::string reason,
                                                        const std::string& note, bool discard) {
  EpisodeRecord e = *episode_;
  if (discard) {
    if (!episode_start_model_) return common::Error{"internal", describe_episode(e) + " has no network to return to"};
    // adopt() checks the scaling (the same) and reserves the units again.
    if (auto a = learner_.adopt(std::move(*episode_start_model_), "the start of " + describe_episode(e)); !a) return a.error();
    spdlog::info("{} discarded: the network is back to its start ({} units)", describe_episode(e), learner_.units());
  }
  e.end_tick = snapshot_.tick;
  e.units_end = static_cast<std::uint32_t>(learner_.units());
  e.outcome = outcome;
  e.reason = std::move(reason);
  e.discarded = discard;
  if (!note.empty()) e.note = e.note.empty() ? note : e.note + "; " + note;
  if (recording_ != nullptr) {
    recording_->episode_ended(e.id, store::EpisodeEnd{*e.end_tick, clock_.now(), std::string(to_string(outcome)),
                                                      e.reason, note, discard, e.units_end});
  }
  EpisodeCounts& n = snapshot_.episodes;
  switch (e.kind) {
    case EpisodeKind::demonstration: discard ? ++n.discarded : ++n.demonstrations; break;
    case EpisodeKind::correction: discard ? ++n.discarded : ++n.corrections; break;
    case EpisodeKind::trial:
      ++n.trials;
      if (outcome == EpisodeOutcome::success) ++n.successes;
      if (e.reason == "takeover") ++n.takeovers;
      break;
    case EpisodeKind::reset: ++n.resets; break;
  }
  episode_.reset();
  episode_start_model_.reset();
  snapshot_.episode = {};
  spdlog::info("{} ended at tick {}: {} ({})", describe_episode(e), *e.end_tick, to_string(outcome), e.reason);
  announce_episode(e, true);
  return e;
}

common::Result<EpisodeRecord> Supervisor::take_over_trial() {
  const std::int64_t trial = episode_->id;
  auto ended = close_episode(EpisodeOutcome::failure, "takeover", {}, false);
  if (!ended) return ended.error();
  // HG-DAgger: what the operator does from here on is learned.
  return open_episode(EpisodeKind::correction, trial, {}, episode_operator_);
}

Outcome Supervisor::run(const EpisodeStartCmd& c) {
  if (episode_) {
    return episode_refusal(Code::illegal_transition, "episode_start: " + describe_episode(*episode_) + " is open; end it with episode_end first");
  }
  if (machine_.safety() != SafetyState::normal) {
    return episode_refusal(Code::illegal_transition, "episode_start: the robot is in " + std::string(machine_.name()) +
                                              "; send reset first");
  }
  // The kind's mode first (autonomous refuses a network without units):
  // nothing is opened when it cannot be entered.
  const bool was_learning = learning_;
  learning_ = learns(c.kind);
  Outcome entered = run(SetModeCmd{episode_mode_of(c.kind)});
  if (entered && is_error(*entered)) {
    learning_ = was_learning;
    return entered;
  }
  auto e = open_episode(c.kind, std::nullopt, c.note, c.operator_name);
  if (!e) {
    learning_ = was_learning;
    return Answer{reply_error(e.error(), Code::store_fault)};
  }
  refresh_snapshot_state();
  return Answer{EpisodeResult{std::move(*e), snapshot_.episodes}};
}

Outcome Supervisor::run(const EpisodeEndCmd& c) {
  if (!episode_) return episode_refusal(Code::illegal_transition, "episode_end: no episode is open (send episode_start)");
  if (c.discard && !learns(episode_->kind)) {
    return episode_refusal(Code::bad_field, "episode_end.discard: " + describe_episode(*episode_) +
                                     " learned nothing (learning is off in a " + std::string(to_string(episode_->kind)) +
                                     "); only a demonstration or a correction can be discarded");
  }
  // The robot stops at the end of every episode; a stopped one (estop,
  // fault) stays stopped until reset.
  if (machine_.safety() == SafetyState::normal && !machine_.idle()) {
    if (Outcome idle = run(SetModeCmd{"idle"}); idle && is_error(*idle)) return idle;
  }
  learning_ = false;
  auto e = close_episode(c.outcome, c.reason.empty() ? "operator" : c.reason, c.note, c.discard);
  if (!e) return Answer{reply_error(e.error(), Code::internal)};
  refresh_snapshot_state();
  return Answer{EpisodeResult{std::move(*e), snapshot_.episodes}};
}

void Supervisor::announce_episode(const EpisodeRecord& e, bool ended) {
  proto::EpisodeEvent ev;
  ev.action = ended ? "end" : "start";
  ev.id = static_cast<std::uint64_t>(e.id);
  ev.kind = std::string(to_string(e.kind));
  if (e.parent) ev.parent = static_cast<std::uint64_t>(*e.parent);
  ev.start_tick = e.start_tick;
  ev.end_tick = e.end_tick;
  if (e.outcome) ev.outcome = std::string(to_string(*e.outcome));
  ev.reason = e.reason;
  ev.discarded = e.discarded;
  ev.units = ended ? e.units_end : e.units_start;
  pending_events_.emplace_back(std::move(ev));
}

void Supervisor::send_pending_events() {
  for (auto& ev : pending_events_) board_.push_reply(LoopReply{0, std::nullopt, std::move(ev)});
  pending_events_.clear();
}

}  // namespace obms
