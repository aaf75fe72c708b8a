#include "obms/control/supervisor.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "obms/control/recording.hpp"
#include "store/codec.hpp"
#include "obms/modes/replay_mode.hpp"

namespace obms {

Supervisor::Supervisor(hal::Robot& robot, hal::SimControl* sim, common::Clock& clock, Blackboard& board,
                       const Config& config, ModeRegistry& modes, Learner& learner, store::SampleSink* sink)
    : robot_(robot),
      sim_(sim),
      clock_(clock),
      board_(board),
      config_(config),
      learner_(learner),
      sink_(sink),
      period_s_(1.0 / config.control.rate_hz),
      machine_(modes),
      gate_(config.safety.deadman_s),
      limiter_(config.safety.limits_enabled, config.safety.max_wheel_speed_rad_s, config.safety.max_wheel_accel_rad_s2,
               robot.description().max_wheel_speed_rad_s),
      power_(config.power),
      odometry_(robot.description(), config.odometry),
      teaching_(config.teaching,
                std::min(config.safety.max_wheel_speed_rad_s, robot.description().max_wheel_speed_rad_s),
                config.safety.neutral_rad_s),
      learning_(config.learning.on_at_start),
      worker_(std::make_unique<Worker>([&board] { board.wake_control(); })) {}

Supervisor::~Supervisor() = default;

void Supervisor::set_recording(Recording* recording, ReplayMode* replay) noexcept {
  recording_ = recording;
  replay_ = replay;
  if (recording_ != nullptr) recording_->attach(*worker_);
}

common::Result<void> Supervisor::start() {
  if (robot_.state() == hal::State::unconfigured) {
    if (auto r = robot_.configure(); !r) return r;
  }
  if (robot_.state() == hal::State::inactive) {
    if (auto r = robot_.activate(); !r) return r;
  }
  // A save cut short by a crash or power loss leaves its temporary file;
  // the model it would have replaced is intact (save_model renames last).
  if (auto stale = learn::remove_stale_temporaries(config_.model.dir); !stale) {
    spdlog::warn("{}", stale.error().message);
  } else {
    for (const auto& p : *stale) spdlog::info("removed {} (a model save interrupted before it completed)", p.string());
  }
  if (!config_.model.load_at_start.empty()) {
    // Before the loop runs: reading the file here delays nothing.
    const auto path = std::filesystem::path(config_.model.dir) / config_.model.load_at_start;
    if (auto r = learner_.load(path); !r) return r;
    model_name_ = config_.model.load_at_start;
    spdlog::info("model {} loaded: {} units", path.string(), learner_.units());
  }
  refresh_snapshot_state();  // the start-up session records the settings in force
  if (recording_ != nullptr) {
    if (auto r = recording_->on_start(recording_view(), snapshot_); !r) return r;
  }
  snapshot_.t = clock_.now();
  refresh_snapshot_state();
  board_.publish(snapshot_);
  return {};
}

void Supervisor::refresh_snapshot_state() noexcept {
  snapshot_.mode.set(machine_.name());
  snapshot_.safety = machine_.safety();
  snapshot_.mode_flags = machine_.flags();
  snapshot_.previous_mode.set(machine_.previous());
  snapshot_.mode_reason = machine_.reason();
  snapshot_.mode_changes = machine_.changes();
  snapshot_.learning = learning_;
  snapshot_.neutral_required = gate_.neutral_required();
  snapshot_.neutral_lease_epoch = gate_.lease_epoch();
  snapshot_.neutral_first_seq = gate_.first_counting_seq();
  snapshot_.deadman_trips = gate_.deadman_trips();
  snapshot_.last_applied_seq = gate_.last_applied_seq();
  snapshot_.units = static_cast<std::uint32_t>(learner_.units());
  snapshot_.observations = learner_.observations();
  snapshot_.network_inputs = static_cast<std::uint32_t>(learner_.network_inputs());
  // status.model is the model object of model_info (PROTOCOL.md section 7).
  snapshot_.samples_used = learner_.samples_used();
  snapshot_.kept_samples = learner_.model().network.kept_samples();
  snapshot_.mirror = learner_.model().mirror.enabled();
  snapshot_.input_kind.set(learner_.input_kind());
  snapshot_.model_name.set(model_name_);
  snapshot_.lockstep_client = lockstep_client_;
  const TeachingConfig& tc = teaching_.settings();
  snapshot_.teaching.perturb_turn = tc.perturb_turn;
  snapshot_.teaching.perturb_tau_s = tc.perturb_tau_s;
  snapshot_.teaching.perturb_max = tc.effective_max();
  snapshot_.teaching.perturb_max_default = !tc.perturb_max.has_value();
  snapshot_.teaching.perturb_seed = tc.perturb_seed;
  snapshot_.teaching.scale_rad_s = teaching_.scale_rad_s();
}

hal::WheelCommand Supervisor::power_capped(const hal::WheelCommand& target) const noexcept {
  const auto cap = power_.speed_cap_rad_s();
  if (!cap) return target;
  const double top = std::max(std::abs(target.left_rad_s), std::abs(target.right_rad_s));
  if (!(top > *cap)) return target;  // also NaN: the limiter zeroes it
  const double k = *cap / top;
  return {target.left_rad_s * k, target.right_rad_s * k};
}

void Supervisor::zero_now() noexcept {
  limiter_.reset();
  snapshot_.wheel_cmd = {};
  // Between ticks too (operator lost, a stop request): written now, and
  // stamped now, so telemetry tells when the wheels got the zero.
  if (robot_.state() == hal::State::active) (void)write_wheels(hal::WheelCommand{}, clock_.now());
  snapshot_.wheel_cmd_t = written_since_;
}

hal::Status Supervisor::write_wheels(const hal::WheelCommand& cmd, common::Duration now) noexcept {
  const hal::Status st = robot_.write(cmd);
  if (st != hal::Status::ok) return st;  // nothing reached the wheels
  if (cmd.left_rad_s != written_.left_rad_s || cmd.right_rad_s != written_.right_rad_s) written_since_ = now;
  written_ = cmd;
  written_t_ = now;
  wrote_between_ticks_ = false;
  return st;
}

double Supervisor::slew_time_s(common::Duration now, bool at_tick) const noexcept {
  // A tick after a tick's write: one period (the ticks' own rate, as ever:
  // lock-step results do not change). A tick after an arrival write, and an
  // arrival write after any write: only the time since that write counts.
  if (at_tick && !wrote_between_ticks_) return period_s_;
  return std::clamp(common::to_seconds(now - written_t_), 0.0, period_s_);
}

void Supervisor::enter_safety(SafetyState state, ModeReason reason, std::string_view fault) noexcept {
  machine_.stop(state, reason);
  (void)robot_.emergency_stop();
  zero_now();
  gate_.require_neutral(input_);
  if (state == SafetyState::fault) {
    snapshot_.fault.set(fault);
    ++snapshot_.faults;
    spdlog::error("HAL fault: {}", fault);
  }
}

void Supervisor::operator_lost() noexcept {
  zero_now();
  gate_.operator_lost(input_);
  // The clock goes back to its free run ([control] lockstep_free_run): a
  // loop still waiting for the lost client's step would never tick again.
  if (lockstep_client_ != 0) spdlog::info("lock-step off (client {} lost the lease)", lockstep_client_);
  lockstep_client_ = 0;
  if (machine_.safety() == SafetyState::normal && machine_.active().needs_operator()) {
    machine_.to_idle(ModeReason::operator_lost);
  }
}

bool Supervisor::sync_lease(std::uint64_t epoch, std::uint64_t holder) noexcept {
  const std::uint64_t before = lease_.holder();
  if (!lease_.update(epoch, holder)) return false;
  if (before != 0) operator_lost();
  gate_.new_lease(lease_.epoch());
  snapshot_.lease_epoch = lease_.epoch();
  if (lockstep_client_ != lease_.holder()) lockstep_client_ = 0;
  if (recording_ != nullptr) recording_->on_lease_change(recording_view(), lease_, snapshot_);
  return true;
}

void Supervisor::stop_for_store_fault() noexcept {
  if (!machine_.moving()) return;
  zero_now();
  gate_.require_neutral(input_);
  machine_.to_idle(ModeReason::store_fault);
  snapshot_.wheel_cmd = {};
  refresh_snapshot_state();
}

void Supervisor::tick() noexcept {
  const common::Duration now = clock_.now();
  board_.operator_input(input_);

  // Lease changes: losing the operator zeroes the wheels at once.
  sync_lease(input_.lease_epoch, input_.holder);

  // Read the robot. A failing read is a fault: stop and report.
  const hal::Status rs = robot_.read(now, frame_);
  if (rs != hal::Status::ok) {
    if (machine_.safety() != SafetyState::fault && machine_.safety() != SafetyState::estop) {
      const auto& h = frame_.health;
      char msg[160];
      std::snprintf(msg, sizeof msg, "HAL read %s (motor board %s, sensor board %s, %u timeouts, %u bad frames)",
                    rs == hal::Status::error ? "failed" : "asked to deactivate", h.motor_board_ok ? "ok" : "silent",
                    h.sensor_board_ok ? "ok" : "silent", h.timeouts, h.bad_frames);
      enter_safety(SafetyState::fault, ModeReason::hal_fault, msg);
    }
    // The HAL contract (hal/robot.hpp): a backend asking to deactivate is
    // deactivated; reset re-activates it.
    if (rs == hal::Status::deactivate && robot_.state() == hal::State::active) (void)robot_.deactivate();
  } else if (machine_.safety() == SafetyState::normal && (frame_.bumper_bits != 0 || frame_.estop)) {
    enter_safety(SafetyState::estop, frame_.bumper_bits != 0 ? ModeReason::bumper : ModeReason::board_estop, {});
  }
  // Only a frame that was read counts: a failed read's encoders are stale.
  if (rs == hal::Status::ok) {
    odometry_.update(frame_);
    if (power_.update(frame_.battery, now)) {
      const PowerStatus& p = power_.status();
      if (p.level == PowerLevel::fault) {
        spdlog::error("battery: {}", p.reason_view());
      } else if (p.level != PowerLevel::ok || p.previous != PowerLevel::absent) {
        spdlog::warn("battery level {} (was {}): {}", to_string(p.level), to_string(p.previous), p.reason_view());
      }
    }
  }
  // [power]: at the critical level (or with no trustworthy battery data) a
  // mode that drives itself stops and leaves for idle; the operator may
  // still drive, slowly (power_capped).
  if (power_.status().restricts && machine_.safety() == SafetyState::normal && drives_itself(machine_.active())) {
    spdlog::warn("leaving {} for idle: {}", machine_.name(), power_.status().reason_view());
    zero_now();
    gate_.require_neutral(input_);
    machine_.to_idle(ModeReason::battery_critical);
  }

  // The operator's command in force (fresh, after neutral), per the mode's policy.
  Mode& mode = machine_.active();
  const GateDecision gate = gate_.decide(now, input_, mode.drive_policy(), machine_.safety() == SafetyState::normal);
  const std::optional<hal::WheelCommand>& op_cmd = gate.command;
  snapshot_.deadman = gate.deadman;

  // The mode decides; the supervisor limits and enforces stops.
  StepResult out;
  hal::WheelCommand cmd{};
  std::optional<hal::WheelCommand> taught;  // ctx.taught_cmd, for the sample
  if (machine_.safety() == SafetyState::normal) {
    // A run's first frame is what a compass measured from the start is
    // measured from (Learner::begin_run), whatever the mode then does with it.
    if (rs == hal::Status::ok && mode.moves()) learner_.run_frame(frame_);
    if (episode_ && episode_->kind == EpisodeKind::trial && op_cmd &&
        (std::abs(op_cmd->left_rad_s) > config_.safety.neutral_rad_s ||
         std::abs(op_cmd->right_rad_s) > config_.safety.neutral_rad_s)) {
      // A drive overriding the network during a trial is a takeover: this
      // tick is the correction's first, and learned (learning_ is read below).
      try {
        if (auto k = take_over_trial(); !k) spdlog::error("takeover: {}", k.error().message);
      } catch (const std::exception& e) {
        spdlog::error("takeover: {}", e.what());
      }
    }
    TickContext ctx{frame_, robot_.description(), common::to_seconds(now), period_s_, op_cmd, learning_, learner_,
                    &teaching_, now, std::nullopt};
    // What the network learns: the operator's command as the limits let the
    // wheels have it (the slew time is the one apply() uses below).
    if (op_cmd) {
      const hal::WheelCommand limited = limiter_.follow(*op_cmd, slew_time_s(now, true));
      ctx.taught_cmd = config_.learning.target_limited ? limited : *op_cmd;
    }
    taught = ctx.taught_cmd;
    mode.step(ctx, out);
    const bool operator_stopped = mode.drive_policy() == DrivePolicy::operator_drives && !op_cmd;
    if (gate.deadman_stop || operator_stopped || !mode.moves()) {
      limiter_.reset();  // zero at once, not slewed down
      cmd = {};
      out.perturbation.reset();
    } else {
      // A teaching perturbation is already in out.target: it is limited like any command.
      cmd = limiter_.apply(power_capped(out.target), slew_time_s(now, true));
    }
    if (write_wheels(cmd, now) != hal::Status::ok) {
      enter_safety(SafetyState::fault, ModeReason::hal_fault, "HAL write failed: the motor board refused the command");
      cmd = {};
      out.perturbation.reset();
    }
  } else if (machine_.safety() == SafetyState::estop && robot_.state() == hal::State::active) {
    (void)write_wheels(hal::WheelCommand{}, now);
  }
  // What an arrival write must not repeat: the operator's command this tick applied.
  written_epoch_ = op_cmd ? input_.lease_epoch : 0;
  written_seq_ = op_cmd ? input_.seq : 0;
  tick_mode_ = &mode;

  snapshot_.tick += 1;
  snapshot_.t = now;
  snapshot_.frame = frame_;
  snapshot_.power = power_.status();
  snapshot_.pose = odometry_.started() ? std::optional<hal::Pose2D>(to_hal_pose(odometry_.pose())) : std::nullopt;
  snapshot_.wheel_cmd = cmd;
  snapshot_.wheel_cmd_t = written_since_;
  snapshot_.operator_cmd = op_cmd;
  snapshot_.learner_out = out.learner_out;
  snapshot_.intervention = out.intervention;
  // Not perturbed this tick: the next perturbation starts from zero.
  if (!out.perturbation) teaching_.rest();
  snapshot_.perturbation = out.perturbation;
  if (out.finished && machine_.safety() == SafetyState::normal && &machine_.active() == &mode) {
    machine_.to_idle(out.finished_reason);
  }
  refresh_snapshot_state();
  // The mode has the last word on what is shown (replay: the recorded sample).
  snapshot_.replay = {};
  if (machine_.safety() == SafetyState::normal) machine_.active().annotate(snapshot_);
  if (recording_ != nullptr && recording_->on_tick(recording_view(), snapshot_) == StoreHealthChange::failed) {
    stop_for_store_fault();
  }
  board_.publish(snapshot_);
  send_pending_events();
  record_sample(out, op_cmd, cmd, taught);
}

std::optional<common::Duration> Supervisor::write_on_arrival() noexcept {
  const common::Duration now = clock_.now();
  board_.operator_input(input_);
  // A lease this thread has not applied yet is process_requests()' to apply
  // first (the change woke the loop as well); only the holder's commands count.
  if (input_.lease_epoch != lease_.epoch() || lease_.holder() == 0 || !input_.has_command) return std::nullopt;
  if (input_.lease_epoch == written_epoch_ && input_.seq == written_seq_) return std::nullopt;  // written already
  if (machine_.safety() != SafetyState::normal || robot_.state() != hal::State::active) return std::nullopt;
  Mode& mode = machine_.active();
  if (mode.drive_policy() == DrivePolicy::none || !mode.moves()) return std::nullopt;
  if (now - written_t_ < kMinWriteGap) return kMinWriteGap - (now - written_t_);

  const GateDecision gate = gate_.decide(now, input_, mode.drive_policy(), true);
  hal::WheelCommand cmd{};
  if (gate.deadman_stop) {
    limiter_.reset();  // as at a tick: zero at once, not slewed down
  } else if (gate.command) {
    hal::WheelCommand target = *gate.command;
    // The learning target's twin moves with every write of the operator's
    // command, so that it stays the wheels' command when nothing perturbs it.
    (void)limiter_.follow(target, slew_time_s(now, false));
    // The tick's teaching perturbation stays on until the next tick draws
    // the next one (it is a per-tick process); never on a neutral command.
    const double eps = config_.safety.neutral_rad_s;
    const bool neutral = std::abs(target.left_rad_s) <= eps && std::abs(target.right_rad_s) <= eps;
    if (tick_mode_ == &mode && snapshot_.perturbation && !neutral) {
      target.left_rad_s += snapshot_.perturbation->left_rad_s;
      target.right_rad_s += snapshot_.perturbation->right_rad_s;
    }
    cmd = limiter_.apply(power_capped(target), slew_time_s(now, false));
  } else {
    return std::nullopt;  // not in force (the neutral latch): the wheels keep what they have
  }
  written_epoch_ = input_.lease_epoch;
  written_seq_ = input_.seq;
  if (cmd.left_rad_s == written_.left_rad_s && cmd.right_rad_s == written_.right_rad_s) {
    // The wheels have it already: no second write. The gate may have
    // changed (a neutral command cleared the latch): published below.
    snapshot_.operator_cmd = gate.command;
  } else if (write_wheels(cmd, now) != hal::Status::ok) {
    enter_safety(SafetyState::fault, ModeReason::hal_fault, "HAL write failed: the motor board refused the command");
  } else {
    wrote_between_ticks_ = true;
    snapshot_.wheel_cmd = cmd;
    snapshot_.wheel_cmd_t = written_since_;
    snapshot_.operator_cmd = gate.command;
  }
  snapshot_.deadman = gate.deadman;
  refresh_snapshot_state();
  board_.publish(snapshot_);
  return std::nullopt;
}

void Supervisor::record_sample(const StepResult& out, const std::optional<hal::WheelCommand>& op_cmd,
                               const hal::WheelCommand& cmd,
                               const std::optional<hal::WheelCommand>& taught) noexcept {
  if (sink_ == nullptr) return;
  sample_.tick = snapshot_.tick;
  sample_.mode = store::codec::make_mode(snapshot_.mode.view());
  sample_.learning = out.learned;
  sample_.frame = frame_;
  sample_.pose = snapshot_.pose;
  sample_.operator_cmd = op_cmd;
  sample_.wheel_cmd = cmd;
  sample_.learner_out_rad_s = out.learner_out;
  sample_.units = static_cast<std::uint32_t>(learner_.units());  // live, also during a replay
  sample_.episode = snapshot_.episode.id;
  // What the learner was given this tick (the modes learn ctx.taught_cmd),
  // so retraining learns the same; nothing when nothing was learned.
  sample_.taught_cmd = out.learned ? taught : std::nullopt;
  (void)sink_->offer(sample_);
}

void Supervisor::process_requests() {
  auto requests = board_.take_requests();
  auto completions = worker_->take_completions();
  // The lease is read after the requests, so it is at least as new as any of
  // them. It is applied before the new holder's requests: otherwise the next
  // tick would treat it as "operator lost" and undo, say, its set_mode. And
  // it is applied even with nothing queued: between two ticks the loop may
  // wait for a lock-step client's step, and a client that left while it was
  // waited for must be seen now (issue 15), not at a tick that never comes.
  const auto [epoch, holder] = board_.lease();
  const bool lease_changed = sync_lease(epoch, holder);
  if (requests.empty() && completions.empty() && !lease_changed) return;
  // Replies go out only after the state they report is published, so a
  // client acting on a reply (drive after set_mode teleop) never meets the
  // previous state in the io thread.
  replies_.clear();
  for (auto& c : completions) complete(c);
  for (auto& r : requests) {
    Outcome result = execute(r, lease_.held_by(r.client_id));
    if (!result) continue;  // the worker answers later
    if (recording_ != nullptr) recording_->after_command(recording_view(), r.command, !is_error(*result), snapshot_);
    answer(ReplyTo{r.client_id, r.id}, std::move(*result));
  }
  refresh_snapshot_state();
  board_.publish(snapshot_);
  // Episode events before the replies: a client reading the reply to its
  // episode_start has already had the event.
  send_pending_events();
  for (auto& reply : replies_) board_.push_reply(std::move(reply));
}

void Supervisor::answer(const ReplyTo& to, Answer answer) {
  if (to.client_id == 0) return;  // an internal job (the start-up session)
  // Encoded on the io thread; it also learns there that the request is done
  // (it counts each client's requests in flight), even when nothing is sent.
  replies_.push_back(LoopReply{to.client_id, to.id, std::move(answer)});
}

void Supervisor::stop() noexcept {
  zero_now();
  if (robot_.state() == hal::State::active) (void)robot_.deactivate();
}

}  // namespace obms
