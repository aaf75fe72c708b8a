// The Supervisor's commands (obms/control/commands.hpp): one function each,
// dispatched by type. Fields were checked by the io thread's decoder; what
// is checked here depends on the state at execution time (lease, mode).
// Anything that reads or writes a file is posted to the worker, and
// complete() finishes it when the worker answers.

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>

#include "common/overloaded.hpp"
#include "obms/control/recording.hpp"
#include "obms/control/supervisor.hpp"
#include "obms/modes/replay_mode.hpp"

namespace obms {

namespace {

using common::Error;
using Code = proto::ErrorCode;

Outcome fail(Code code, std::string message) { return Answer{ReplyError{code, std::move(message)}}; }
template <class R>
Outcome ok(R result) { return Answer{std::move(result)}; }

using common::Overloaded;

}  // namespace

Outcome Supervisor::execute(const LoopRequest& r, bool is_holder) {
  const std::string type = command_name(r.command);
  // Requests served by the recording (session_*, replay, retrain).
  if (Recording::handles(r.command)) {
    if (recording_ == nullptr) return fail(Code::no_store, type + " needs a database: start obms with --db FILE");
    if (!std::holds_alternative<SessionListCmd>(r.command) && !std::holds_alternative<EpisodeListCmd>(r.command) &&
        !is_holder) {
      return fail(Code::forbidden, type + " needs the operator lease (it was lost or taken over)");
    }
    if (std::holds_alternative<ReplayCmd>(r.command) && !machine_.idle()) {
      // Checked again when the session is open (begin_replay): the mode may change meanwhile.
      return fail(Code::wrong_mode, "replay is only allowed in idle (mode is " + std::string(machine_.name()) + ")");
    }
    return recording_->execute(recording_view(), r, snapshot_);
  }
  if (std::holds_alternative<ReplayStopCmd>(r.command)) {
    if (recording_ == nullptr) return fail(Code::no_store, type + " needs a database: start obms with --db FILE");
    if (!is_holder) return fail(Code::forbidden, type + " needs the operator lease (it was lost or taken over)");
    return end_replay();
  }
  if (std::holds_alternative<ModelInfoCmd>(r.command)) return ok(model_object());
  if (const auto* e = std::get_if<EstopCmd>(&r.command)) return run(*e, r, is_holder);
  if (!is_holder) return fail(Code::forbidden, type + " needs the operator lease (it was lost or taken over)");
  if (auto no = episode_forbids(r.command)) return Answer{std::move(*no)};
  return std::visit(Overloaded{
                        [&](const ModelSaveCmd& c) { return run(c, r); },
                        [&](const ModelLoadCmd& c) { return run(c, r); },
                        [&](const LockstepCmd& c) { return run(c, r); },
                        [&](const auto& c) -> Outcome {
                          if constexpr (requires { this->run(c); }) {
                            return run(c);
                          } else {
                            return fail(Code::internal, type + " reached the supervisor");
                          }
                        },
                    },
                    r.command);
}

Outcome Supervisor::run(const SetModeCmd& c) {
  const std::string previous(machine_.name());
  if (safety_of_state_name(c.mode) != SafetyState::normal) {
    return fail(Code::illegal_transition, "set_mode cannot enter " + c.mode + " (use the estop request)");
  }
  Mode* next = machine_.registry().find(c.mode);
  if (machine_.safety() == SafetyState::normal && !machine_.active().selectable() && next != machine_.registry().idle()) {
    return fail(Code::illegal_transition, previous + " -> " + c.mode + " is not allowed: set idle first (it ends the " +
                                          previous + ")");
  }
  if (next == nullptr) {
    // What set_mode can enter: not estop/fault, nor replay (its own request).
    std::string accepted;
    for (const auto& n : machine_.registry().names()) {
      const Mode* m = machine_.registry().find(n);
      if (m != nullptr && m->selectable()) accepted += (accepted.empty() ? "" : ", ") + n;
    }
    return fail(Code::bad_field, "set_mode.mode: unknown mode '" + c.mode + "' (set_mode accepts: " + accepted + ")");
  }
  if (machine_.safety() != SafetyState::normal) {
    return fail(Code::illegal_transition, previous + " -> " + c.mode + " is not allowed: send reset first");
  }
  if (next != &machine_.active()) {
    if (!next->selectable()) {
      return fail(Code::illegal_transition, "set_mode cannot enter " + c.mode + ": it has its own request");
    }
    if (power_.status().restricts && drives_itself(*next)) {
      return fail(Code::battery_low, "set_mode " + c.mode + " refused: " + std::string(power_.status().reason_view()) +
                                         " (teleop is allowed, at most " +
                                         fmt::format("{}", *power_.speed_cap_rad_s()) + " rad/s per wheel)");
    }
    if (auto e = next->enter(learner_); !e) {
      return Answer{reply_error(e.error(), Code::internal, {Code::no_model, Code::illegal_transition})};
    }
    // Into a mode where the operator drives, or one that holds still: the
    // next command must start from neutral.
    if (next->drive_policy() == DrivePolicy::operator_drives || !next->moves()) gate_.require_neutral(input_);
    if (!next->moves()) zero_now();
    // Leaving a mode that holds still starts a run: a compass measured from
    // the start (Learner::begin_run) takes its reference from the first
    // frame. Teleop <-> autonomous (a correction) continues the run.
    if (next->moves() && !machine_.active().moves()) learner_.begin_run();
    machine_.switch_to(*next, ModeReason::request);
  }
  if (episode_ && episode_->kind == EpisodeKind::trial && c.mode == "teleop") {
    // The operator took the trial over: the rest of it is a correction.
    if (auto k = take_over_trial(); !k) spdlog::error("takeover: {}", k.error().message);
  }
  return ok(ModeResult{std::string(machine_.name()), previous});
}

Outcome Supervisor::run(const SetLearningCmd& c) {
  TeachingConfig next = teaching_.settings();
  const bool changed = c.perturb_turn || c.perturb_tau_s || c.perturb_max_given || c.perturb_seed;
  if (c.perturb_turn) next.perturb_turn = *c.perturb_turn;
  if (c.perturb_tau_s) next.perturb_tau_s = *c.perturb_tau_s;
  if (c.perturb_max_given) next.perturb_max = c.perturb_max;
  if (c.perturb_seed) next.perturb_seed = *c.perturb_seed;
  // Checked against the settings in force: all or nothing changes.
  if (auto k = check_teaching(next); !k) return fail(Code::bad_field, "set_learning." + k.error().message);
  learning_ = c.on;
  spdlog::info("learning {}", learning_ ? "on" : "off");
  if (changed) {
    teaching_.configure(next);
    ++snapshot_.teaching.changes;  // the store records the new settings (obms/control/recording.cpp)
    spdlog::info("teaching perturbation: perturb_turn {}, perturb_tau_s {} s, perturb_max {}, seed {} ({:.3f} rad/s sigma)",
                 next.perturb_turn, next.perturb_tau_s, next.effective_max(), next.perturb_seed,
                 teaching_.sigma_rad_s());
  }
  refresh_snapshot_state();
  return ok(LearningResult{learning_, snapshot_.teaching, snapshot_.perturbation.has_value()});
}

Outcome Supervisor::run(const EstopCmd&, const LoopRequest& r, bool is_holder) {
  // Monitors may stop the robot when configured, but a control client that
  // lost the lease while asking is refused like any other late request.
  if (!is_holder && !(config_.server.monitor_may_estop && !r.lease_holder)) {
    return fail(Code::forbidden, "estop needs the operator lease");
  }
  if (machine_.safety() != SafetyState::estop) enter_safety(SafetyState::estop, ModeReason::estop_request, {});
  return ok(ModeResult{std::string(machine_.name()), std::nullopt});
}

Outcome Supervisor::run(const ResetCmd&) {
  if (machine_.safety() == SafetyState::estop) {
    if (frame_.bumper_bits != 0) {
      return fail(Code::bumper_pressed, "a bumper is still pressed (bits " + std::to_string(frame_.bumper_bits) +
                                        "): free the robot before reset");
    }
    if (robot_.reset_emergency_stop() != hal::Status::ok) {
      return fail(Code::hal_fault, "the board refused to clear the emergency stop");
    }
  } else if (machine_.safety() == SafetyState::fault) {
    (void)robot_.reset_emergency_stop();
    if (robot_.state() == hal::State::inactive) {
      if (auto a = robot_.activate(); !a) return fail(Code::hal_fault, a.error().message);
    }
    hal::SensorFrame probe;
    if (robot_.read(clock_.now(), probe) != hal::Status::ok) {
      return fail(Code::hal_fault, std::string("the HAL still fails: ") + std::string(snapshot_.fault.view()));
    }
    snapshot_.fault.set("");
  } else {
    return ok(ModeResult{std::string(machine_.name()), std::nullopt});
  }
  machine_.clear();
  gate_.require_neutral(input_);
  limiter_.reset();
  return ok(ModeResult{std::string(machine_.name()), std::nullopt});
}

Outcome Supervisor::run(const ModelSaveCmd& c, const LoopRequest& r) {
  const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / c.name);
  // A copy of the network goes to the worker: serialising, writing and
  // fsyncing a large model would otherwise stall the control loop.
  learn::Model copy = learner_.model();
  learn::set_provenance(copy, {"obms", std::string(learner_.input_kind()), snapshot_.tick,
                               sim_ != nullptr ? std::optional<std::string>(sim_->world_name()) : std::nullopt});
  const ReplyTo to{r.client_id, r.id};
  worker_->post([to, name = c.name, path, model = std::move(copy)]() -> Completion {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) {
      return ModelWritten{to, name, ReplyError{Code::model_io, "cannot create the model directory " + path.parent_path().string() + ": " + ec.message()}};
    }
    if (auto s = learn::save_model(model, path); !s) return ModelWritten{to, name, ReplyError{Code::model_io, s.error().message}};
    return ModelWritten{to, name, ModelSavedResult{path.string(), model.network.units()}};
  }, to);
  return std::nullopt;
}

Outcome Supervisor::run(const ModelLoadCmd& c, const LoopRequest& r) {
  if (machine_.mode_drives()) {
    return fail(Code::wrong_mode, "model_load is not allowed while the network drives (" + std::string(machine_.name()) +
                                  "); set idle first");
  }
  const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / c.name);
  const ReplyTo to{r.client_id, r.id};
  worker_->post([to, name = c.name, path]() -> Completion {
    return ModelRead{to, name, path.string(), Learner::read_model(path), std::nullopt};
  }, to);
  return std::nullopt;
}

Outcome Supervisor::run(const ModelResetCmd&) {
  if (machine_.mode_drives()) {
    return fail(Code::wrong_mode, "model_reset is not allowed while the network drives (" + std::string(machine_.name()) +
                                  "); set idle first");
  }
  learner_.reset();
  model_name_.clear();
  return ok(model_object());
}

Outcome Supervisor::run(const ModelConsolidateCmd&) {
  // The refit runs here, on the control thread, so it is allowed only
  // while nothing moves: in idle the wheels are at zero and the operator
  // gate has nothing to watch; a slow refit delays telemetry, not safety.
  if (!machine_.idle()) {
    return fail(Code::wrong_mode, "model_consolidate is only allowed in idle (the refit pauses the control loop); "
                              "set idle first");
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto c = learner_.consolidate();
  if (!c) return Answer{reply_error(c.error(), Code::internal, {Code::no_samples, Code::ill_conditioned})};
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  spdlog::info("model consolidated over {} samples: rmse {:.4f} -> {:.4f} ({:.1f} ms)", c->samples, c->rmse_before,
               c->rmse_after, ms);
  return ok(ConsolidatedResult{learner_.units(), c->samples, c->rmse_before, c->rmse_after, c->width,
                                std::round(ms * 10.0) / 10.0});
}

Outcome Supervisor::run(const LockstepCmd& c, const LoopRequest& r) {
  if (config_.control.clock != ClockKind::lockstep) {
    return fail(Code::not_lockstep, "obms runs the real clock; start it with --clock lockstep (simulated backend)");
  }
  lockstep_client_ = c.enable ? r.client_id : 0;
  spdlog::info("lock-step {} (client {})", c.enable ? "on" : "off", r.client_id);
  return ok(LockstepResult{c.enable, snapshot_.tick});
}

Outcome Supervisor::run(const OdometryResetCmd& c) {
  // Allowed in every mode: resetting at a known landmark while driving is
  // what a user does; only the estimate changes, never the wheels.
  odometry_.reset({c.x_m, c.y_m, c.heading_deg * M_PI / 180.0});
  snapshot_.pose = to_hal_pose(odometry_.pose());
  spdlog::info("odometry reset to x {:.3f} m, y {:.3f} m, heading {:.1f} deg", c.x_m, c.y_m, c.heading_deg);
  const auto& p = odometry_.pose();
  return ok(PoseResult{p.x_m, p.y_m, p.heading_rad * 180.0 / M_PI});
}

Outcome Supervisor::run(const SimPlaceCmd& c) {
  if (sim_ == nullptr) return fail(Code::not_simulated, "sim_place needs a simulated backend (this robot is real)");
  // In estop this is the simulated equivalent of a person lifting the robot
  // off the wall: the body moves, the bumpers release, and the mode stays
  // estop until the client sends reset.
  if (!machine_.idle() && machine_.safety() != SafetyState::estop) {
    return fail(Code::wrong_mode, "sim_place is only allowed in idle or estop (the robot must not be driven)");
  }
  const hal::Pose2D pose{c.x_m, c.y_m, c.heading_deg * M_PI / 180.0};
  if (auto p = sim_->place(pose); !p) return fail(Code::bad_field, "sim_place: " + p.error().message);
  // place() releases the bumpers; the next tick reads that, but a reset sent
  // before it must not be refused on the stale frame.
  frame_.bumper_bits = 0;
  limiter_.reset();
  return ok(PoseResult{c.x_m, c.y_m, c.heading_deg});
}

Outcome Supervisor::run(const SimNoiseCmd& c) {
  if (sim_ == nullptr) return fail(Code::not_simulated, "sim_noise needs a simulated backend (this robot is real)");
  sim_->set_noise_scale(c.scale);
  return ok(NoiseResult{c.scale});
}

Outcome Supervisor::run(const SimReseedCmd& c) {
  if (sim_ == nullptr) return fail(Code::not_simulated, "sim_reseed needs a simulated backend (this robot is real)");
  sim_->reseed(c.seed);
  return ok(SeedResult{c.seed});
}

common::Result<void> Supervisor::adopt_model(learn::Model model, const std::string& name, const std::string& path) {
  if (auto a = learner_.adopt(std::move(model), path); !a) return a;
  model_name_ = name;
  spdlog::info("model loaded from {} ({} units)", path, learner_.units());
  return {};
}

Answer Supervisor::begin_replay(std::shared_ptr<store::Replayer> replayer) {
  if (replay_ == nullptr) return refuse(Code::no_store, "replay needs a database: start obms with --db FILE");
  if (!machine_.idle()) {
    return refuse(Code::wrong_mode, "replay is only allowed in idle (mode is " + std::string(machine_.name()) + ")");
  }
  const auto info = replayer->session();
  const double rate = replayer->rate();
  replay_->prepare(std::move(replayer));
  if (auto e = replay_->enter(learner_); !e) return reply_error(e.error(), Code::internal, {Code::illegal_transition});
  zero_now();
  machine_.switch_to(*replay_, ModeReason::replay);
  spdlog::info("replaying session {} at rate {} ({} samples)", info.id, rate, info.sample_count);
  return ReplayStartedResult{info.id, rate, info.sample_count};
}

Answer Supervisor::end_replay() {
  if (replay_ == nullptr || &machine_.active() != replay_ || machine_.safety() != SafetyState::normal) {
    return refuse(Code::wrong_mode, "no replay is running");
  }
  ReplayStoppedResult result{replay_->replayer()->session().id, replay_->played()};
  machine_.to_idle(ModeReason::replay_end);
  return result;
}

void Supervisor::complete(Completion& completion) {
  std::visit(Overloaded{
                 [&](AnswerReady& c) { answer(c.to, std::move(c.answer)); },
                 [&](ModelWritten& c) {
                   if (const auto* saved = std::get_if<ModelSavedResult>(&c.answer)) {
                     model_name_ = c.name;
                     spdlog::info("model saved to {} ({} units)", saved->path, saved->units);
                   }
                   answer(c.to, std::move(c.answer));
                 },
                 [&](ModelRead& c) {
                   // The mode and lease may have changed while the file was read.
                   auto refuse_with = [&](Code code, std::string message) { answer(c.to, refuse(code, std::move(message))); };
                   const std::string saved = c.retrain ? "; the model is saved as " + c.path : "";
                   if (!lease_.held_by(c.to.client_id)) return refuse_with(Code::forbidden, "the operator lease was lost" + saved);
                   if (c.retrain ? !machine_.idle() : machine_.mode_drives()) {
                     return refuse_with(Code::wrong_mode,
                                        std::string(c.retrain ? "retrain load is only allowed in idle"
                                                              : "model_load is not allowed while the network drives") +
                                            " (mode is " + std::string(machine_.name()) + ")" + saved);
                   }
                   if (!c.model) return answer(c.to, reply_error(c.model.error(), Code::bad_model, {Code::model_io}));
                   if (auto a = adopt_model(std::move(*c.model), c.name, c.path); !a) {
                     return answer(c.to, reply_error(a.error(), Code::bad_model, {Code::model_io}));
                   }
                   if (recording_ != nullptr) recording_->model_replaced(recording_view(), snapshot_);
                   if (c.retrain) {
                     c.retrain->loaded = true;
                     return answer(c.to, std::move(*c.retrain));
                   }
                   answer(c.to, model_object());
                 },
                 [&](ReplayOpened& c) {
                   // Straight to the mode's owner: the store's part is done.
                   if (auto* e = std::get_if<ReplyError>(&c.replayer)) return answer(c.to, std::move(*e));
                   if (!lease_.held_by(c.to.client_id)) {
                     return answer(c.to, refuse(Code::forbidden, "replay needs the operator lease (it was lost or taken over)"));
                   }
                   // begin_replay checks the mode again: it may have changed meanwhile.
                   answer(c.to, begin_replay(std::move(std::get<std::shared_ptr<store::Replayer>>(c.replayer))));
                 },
                 [&](SessionOpened& c) {
                   if (recording_ != nullptr) answer(c.to, recording_->session_opened(recording_view(), c, snapshot_));
                 },
             },
             completion);
}

ModelResult Supervisor::model_object() {
  // From the snapshot, refreshed first: the object status.model shows.
  refresh_snapshot_state();
  return ModelResult{model_summary(snapshot_)};
}

}  // namespace obms
