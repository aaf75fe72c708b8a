#include "obms/supervisor.hpp"

#include "obms/recording.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

namespace obms {

namespace {

using proto::Json;

Json error_json(std::string_view code, std::string_view message) {
  return Json{{"code", code}, {"message", message}};
}

// Model names: a file name inside [model] dir, nothing that walks out of it.
bool valid_model_name(const std::string& s) {
  if (s.empty() || s.size() > 128 || s.front() == '.') return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

}  // namespace

Supervisor::Supervisor(hal::Robot& robot, hal::SimControl* sim, common::Clock& clock, Blackboard& board,
                       const Config& config, ModeRegistry& modes, Learner& learner, store::SampleSink* sink)
    : robot_(robot),
      sim_(sim),
      clock_(clock),
      board_(board),
      config_(config),
      modes_(modes),
      learner_(learner),
      sink_(sink),
      period_s_(1.0 / config.control.rate_hz),
      limiter_(config.safety.limits_enabled, config.safety.max_wheel_speed_rad_s, config.safety.max_wheel_accel_rad_s2,
               robot.description().max_wheel_speed_rad_s),
      teaching_(config.teaching,
                std::min(config.safety.max_wheel_speed_rad_s, robot.description().max_wheel_speed_rad_s),
                config.safety.neutral_rad_s) {
  mode_ = modes_.find("idle");
  learning_ = config.learning.on_at_start;
}

std::string_view Supervisor::current_name() const noexcept {
  if (safety_ == SafetyState::estop) return "estop";
  if (safety_ == SafetyState::fault) return "fault";
  if (recording_ != nullptr && recording_->replaying()) return "replay";
  return mode_ != nullptr ? mode_->name() : "idle";
}

common::Result<void> Supervisor::start() {
  if (mode_ == nullptr) return common::fail("internal", "the mode registry has no idle mode");
  if (robot_.state() == hal::State::unconfigured) {
    if (auto r = robot_.configure(); !r) return r;
  }
  if (robot_.state() == hal::State::inactive) {
    if (auto r = robot_.activate(); !r) return r;
  }
  if (!config_.model.load_at_start.empty()) {
    const auto path = std::filesystem::path(config_.model.dir) / config_.model.load_at_start;
    if (auto r = learner_.load(path); !r) return r;
    model_name_ = config_.model.load_at_start;
    spdlog::info("model {} loaded: {} units", path.string(), learner_.units());
  }
  refresh_snapshot_state();  // the start-up session records the settings in force
  if (recording_ != nullptr) {
    if (auto r = recording_->on_start(*this); !r) return r;
  }
  snapshot_.mode.set("idle");
  snapshot_.previous_mode.set("idle");
  snapshot_.t = clock_.now();
  refresh_snapshot_state();
  board_.publish(snapshot_);
  return {};
}

void Supervisor::refresh_snapshot_state() noexcept {
  snapshot_.learning = learning_;
  snapshot_.neutral_required = need_neutral_;
  snapshot_.units = static_cast<std::uint32_t>(learner_.units());
  snapshot_.observations = learner_.observations();
  snapshot_.network_inputs = static_cast<std::uint32_t>(learner_.network_inputs());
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

void Supervisor::change_mode(Mode* next, ModeReason reason) {
  const std::string_view before = current_name();
  if (mode_ != nullptr && mode_ != next) mode_->exit();
  mode_ = next;
  const std::string_view after = current_name();
  if (before == after) return;
  snapshot_.previous_mode.set(before);
  snapshot_.mode.set(after);
  snapshot_.mode_reason = reason;
  ++snapshot_.mode_changes;
  spdlog::info("mode {} -> {} ({})", before, after, to_string(reason));
  if (mode_callback_) mode_callback_(after);
}

void Supervisor::zero_now() noexcept {
  limiter_.reset();
  snapshot_.wheel_cmd = {};
  if (robot_.state() == hal::State::active) (void)robot_.write(hal::WheelCommand{});
}

void Supervisor::enter_safety(SafetyState state, ModeReason reason, std::string_view fault) noexcept {
  const std::string_view before = current_name();
  if (mode_ != nullptr) mode_->exit();
  mode_ = modes_.find("idle");
  safety_ = state;
  (void)robot_.emergency_stop();
  zero_now();
  need_neutral_ = true;
  stop_seq_ = input_.seq;
  if (state == SafetyState::fault) {
    snapshot_.fault.set(fault);
    ++snapshot_.faults;
    spdlog::error("HAL fault: {}", fault);
  }
  snapshot_.previous_mode.set(before);
  snapshot_.mode.set(current_name());
  snapshot_.mode_reason = reason;
  ++snapshot_.mode_changes;
  spdlog::warn("mode {} -> {} ({})", before, current_name(), to_string(reason));
  if (mode_callback_) mode_callback_(current_name());
}

void Supervisor::operator_lost() noexcept {
  zero_now();
  need_neutral_ = true;
  had_fresh_command_ = false;
  lockstep_client_ = 0;
  if (safety_ == SafetyState::normal && mode_ != nullptr && mode_->moves()) {
    change_mode(modes_.find("idle"), ModeReason::operator_lost);
  }
}

void Supervisor::sync_lease(std::uint64_t epoch, std::uint64_t holder) noexcept {
  if (epoch == lease_epoch_) return;
  if (lease_holder_ != 0) operator_lost();
  lease_epoch_ = epoch;
  lease_holder_ = holder;
  stop_seq_ = 0;
  if (lockstep_client_ != lease_holder_) lockstep_client_ = 0;
}

void Supervisor::tick() noexcept {
  const common::Duration now = clock_.now();
  board_.operator_input(input_);

  // Lease changes: losing the operator zeroes the wheels at once.
  sync_lease(input_.lease_epoch, input_.holder);

  // Read the robot. A failing read is a fault: stop and report.
  const hal::Status rs = robot_.read(now, frame_);
  if (rs != hal::Status::ok) {
    if (safety_ != SafetyState::fault && safety_ != SafetyState::estop) {
      const auto& h = frame_.health;
      char msg[160];
      std::snprintf(msg, sizeof msg, "HAL read %s (motor board %s, sensor board %s, %u timeouts, %u bad frames)",
                    rs == hal::Status::error ? "failed" : "asked to deactivate", h.motor_board_ok ? "ok" : "silent",
                    h.sensor_board_ok ? "ok" : "silent", h.timeouts, h.bad_frames);
      enter_safety(SafetyState::fault, ModeReason::hal_fault, msg);
    }
  } else if (safety_ == SafetyState::normal && (frame_.bumper_bits != 0 || frame_.estop)) {
    enter_safety(SafetyState::estop, frame_.bumper_bits != 0 ? ModeReason::bumper : ModeReason::board_estop, {});
  }

  // The operator's command in force: fresh (deadman), newer than the last
  // stop and, after a stop, starting from neutral.
  std::optional<hal::WheelCommand> op_cmd;
  bool deadman_zero = false;
  const bool drives = safety_ == SafetyState::normal && mode_ != nullptr && mode_->accepts_drive();
  if (drives && input_.has_command) {
    const bool fresh = common::to_seconds(now - input_.received_t) <= config_.safety.deadman_s + 1e-9;
    if (!fresh) {
      if (had_fresh_command_) {
        had_fresh_command_ = false;
        if (mode_->name() != "autonomous") {  // an intervention simply ends; teleop stops
          ++snapshot_.deadman_trips;
          need_neutral_ = true;
          stop_seq_ = input_.seq;
          deadman_zero = true;
          spdlog::warn("deadman: no drive command for {:.3f} s, wheels zeroed", config_.safety.deadman_s);
        }
      }
      snapshot_.deadman = mode_->name() != "autonomous";
    } else if (input_.seq > stop_seq_ || !need_neutral_) {
      snapshot_.deadman = false;
      // A neutral command newer than the stop counts even if a later one has
      // already replaced it in the mailbox (the operator moved on quickly).
      if (need_neutral_ && input_.neutral_seq > stop_seq_ && input_.neutral_seen) need_neutral_ = false;
      if (!need_neutral_) {
        op_cmd = input_.command;
        had_fresh_command_ = true;
        snapshot_.last_applied_seq = input_.seq;
      }
    }
  } else {
    snapshot_.deadman = drives && mode_->name() == "teleop";
  }

  // The mode decides; the supervisor limits and enforces stops.
  StepResult out;
  hal::WheelCommand cmd{};
  if (safety_ == SafetyState::normal && mode_ != nullptr) {
    TickContext ctx{frame_, robot_.description(), common::to_seconds(now), period_s_, op_cmd, learning_, learner_,
                    &teaching_};
    mode_->step(ctx, out);
    const bool teleop_stopped = mode_->name() == "teleop" && !op_cmd;
    if (deadman_zero || teleop_stopped || !mode_->moves()) {
      limiter_.reset();  // zero at once, not slewed down
      cmd = {};
      out.perturbation.reset();
    } else {
      // A teaching perturbation is already in out.target: it is limited like any command.
      cmd = limiter_.apply(out.target, period_s_);
    }
    if (robot_.write(cmd) != hal::Status::ok) {
      enter_safety(SafetyState::fault, ModeReason::hal_fault, "HAL write failed: the motor board refused the command");
      cmd = {};
      out.perturbation.reset();
    }
  } else if (safety_ == SafetyState::estop && robot_.state() == hal::State::active) {
    (void)robot_.write(hal::WheelCommand{});
  }

  snapshot_.tick += 1;
  snapshot_.t = now;
  snapshot_.frame = frame_;
  snapshot_.wheel_cmd = cmd;
  snapshot_.operator_cmd = op_cmd;
  snapshot_.learner_out = out.learner_out;
  snapshot_.intervention = out.intervention;
  // Not perturbed this tick: the next perturbation starts from zero.
  if (!out.perturbation) teaching_.rest();
  snapshot_.perturbation = out.perturbation;
  refresh_snapshot_state();
  if (recording_ != nullptr) recording_->on_tick(*this);
  board_.publish(snapshot_);

  if (sink_ != nullptr) {
    sample_.tick = snapshot_.tick;
    sample_.mode = {};
    const auto name = snapshot_.mode.view();
    for (std::size_t i = 0; i < name.size() && i + 1 < sample_.mode.size(); ++i) sample_.mode[i] = name[i];
    sample_.learning = out.learned;
    sample_.frame = frame_;
    sample_.operator_cmd = op_cmd;
    sample_.wheel_cmd = cmd;
    sample_.learner_out_rad_s = out.learner_out;
    sample_.units = static_cast<std::uint32_t>(learner_.units());  // live, also during a replay
    (void)sink_->offer(sample_);
  }
}

void Supervisor::process_requests() {
  auto requests = board_.take_requests();
  if (requests.empty()) return;
  const auto [epoch, holder] = board_.lease();
  // Apply a lease change before the new holder's requests: otherwise the
  // next tick would treat it as "operator lost" and undo, say, its set_mode.
  sync_lease(epoch, holder);
  // Replies go out only after the state they report is published, so a
  // client acting on a reply (drive after set_mode teleop) never meets the
  // previous state in the io thread.
  replies_.clear();
  for (auto& r : requests) {
    Json result = execute(r, holder);
    if (Recording::is_deferred(result)) continue;  // the recording worker replies later
    LoopReply reply;
    reply.client_id = r.client_id;
    const bool failed = result.contains("code") && result.size() == 2 && result.contains("message");
    if (recording_ != nullptr) recording_->after_request(*this, r, failed);
    if (failed) {
      reply.message = proto::make_error(r.id, result["code"].get<std::string>(), result["message"].get<std::string>());
    } else if (r.id) {
      reply.message = proto::make_reply(*r.id, std::move(result));
    } else {
      reply.send = false;
    }
    if (reply.send) replies_.push_back(std::move(reply));
  }
  refresh_snapshot_state();
  board_.publish(snapshot_);
  for (auto& reply : replies_) board_.push_reply(std::move(reply));
}

Json Supervisor::execute(const LoopRequest& r, std::uint64_t holder) {
  const bool is_holder = holder != 0 && r.client_id == holder;
  const auto& t = r.type;
  if (t == "model_info") return model_object();
  if (Recording::handles(t)) {
    if (recording_ == nullptr) return error_json("no_store", t + " needs a database: start obms with --db FILE");
    return recording_->execute(*this, r, is_holder);
  }
  if (t == "set_mode" && recording_ != nullptr && recording_->replaying()) {
    if (!is_holder) return error_json("forbidden", "set_mode needs the operator lease (it was lost or taken over)");
    return recording_->set_mode_in_replay(*this, r.body);
  }
  if (t == "estop") {
    if (!is_holder && !(config_.server.monitor_may_estop && !r.lease_holder)) {
      return error_json("forbidden", "estop needs the operator lease");
    }
    if (safety_ != SafetyState::estop) enter_safety(SafetyState::estop, ModeReason::estop_request, {});
    return Json{{"mode", "estop"}};
  }
  if (!is_holder) return error_json("forbidden", t + " needs the operator lease (it was lost or taken over)");
  if (t == "set_mode") return set_mode(r.body);
  if (t == "set_learning") return set_learning(r.body);
  if (t == "reset") return reset_request();
  if (t == "model_save" || t == "model_load") {
    std::string name = "model.json";
    if (t == "model_load" || proto::has(r.body, "name")) {
      auto n = proto::get_string(r.body, "name", 128, t);
      if (!n) return error_json(n.error().code, n.error().message);
      name = *n;
    }
    if (!valid_model_name(name)) {
      return error_json("bad_field", t + ".name: '" + name +
                                         "' is not a model name (letters, digits, '.', '_', '-', not starting with '.')");
    }
    const auto path = std::filesystem::absolute(std::filesystem::path(config_.model.dir) / name);
    if (t == "model_save") {
      std::error_code ec;
      std::filesystem::create_directories(path.parent_path(), ec);
      if (ec) return error_json("model_io", "cannot create the model directory " + path.parent_path().string() + ": " + ec.message());
      Json meta{{"saved_by", "obms"}, {"inputs", learner_.input_kind()}, {"tick", snapshot_.tick}};
      if (sim_ != nullptr) meta["world"] = sim_->world_name();
      if (auto s = learner_.save(path, meta); !s) return error_json("model_io", s.error().message);
      model_name_ = name;
      spdlog::info("model saved to {} ({} units)", path.string(), learner_.units());
      return Json{{"path", path.string()}, {"units", learner_.units()}};
    }
    if (safety_ == SafetyState::normal && mode_ != nullptr && mode_->name() == "autonomous") {
      return error_json("wrong_mode", "model_load is not allowed while the network drives (autonomous); set idle first");
    }
    if (auto l = learner_.load(path); !l) return error_json(l.error().code, l.error().message);
    model_name_ = name;
    spdlog::info("model loaded from {} ({} units)", path.string(), learner_.units());
    return model_object();
  }
  if (t == "model_reset") {
    if (safety_ == SafetyState::normal && mode_ != nullptr && mode_->name() == "autonomous") {
      return error_json("wrong_mode", "model_reset is not allowed while the network drives (autonomous); set idle first");
    }
    learner_.reset();
    model_name_.clear();
    return model_object();
  }
  if (t == "model_consolidate") {
    // The refit runs here, on the control thread, so it is allowed only
    // while nothing moves: in idle the wheels are at zero and the operator
    // gate has nothing to watch; a slow refit delays telemetry, not safety.
    if (!(safety_ == SafetyState::normal && mode_ != nullptr && mode_->name() == "idle")) {
      return error_json("wrong_mode", "model_consolidate is only allowed in idle (the refit pauses the control loop); "
                                      "set idle first");
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto c = learner_.consolidate();
    if (!c) return error_json(c.error().code, c.error().message);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    spdlog::info("model consolidated over {} samples: rmse {:.4f} -> {:.4f} ({:.1f} ms)", c->samples, c->rmse_before,
                 c->rmse_after, ms);
    return Json{{"units", learner_.units()},         {"samples", c->samples},
                {"rmse_before", c->rmse_before},     {"rmse_after", c->rmse_after},
                {"width", c->width},                 {"duration_ms", std::round(ms * 10.0) / 10.0}};
  }
  if (t == "lockstep") {
    if (config_.control.clock != ClockKind::lockstep) {
      return error_json("not_lockstep", "obms runs the real clock; start it with --clock lockstep (simulated backend)");
    }
    auto en = proto::get_bool(r.body, "enable", "lockstep");
    if (!en) return error_json(en.error().code, en.error().message);
    lockstep_client_ = *en ? r.client_id : 0;
    spdlog::info("lock-step {} (client {})", *en ? "on" : "off", r.client_id);
    return Json{{"enabled", *en}, {"tick", snapshot_.tick}};
  }
  if (t.rfind("sim_", 0) == 0) {
    if (sim_ == nullptr) return error_json("not_simulated", t + " needs a simulated backend (this robot is real)");
    if (t == "sim_place") {
      // In estop this is the simulated equivalent of a person lifting the
      // robot off the wall: the body moves, the bumpers release, and the mode
      // stays estop until the client sends reset.
      const bool idle = safety_ == SafetyState::normal && mode_ != nullptr && mode_->name() == "idle";
      if (!idle && safety_ != SafetyState::estop) {
        return error_json("wrong_mode", "sim_place is only allowed in idle or estop (the robot must not be driven)");
      }
      auto x = proto::get_number(r.body, "x", -1e6, 1e6, "sim_place");
      if (!x) return error_json(x.error().code, x.error().message);
      auto y = proto::get_number(r.body, "y", -1e6, 1e6, "sim_place");
      if (!y) return error_json(y.error().code, y.error().message);
      auto h = proto::get_number(r.body, "heading_deg", -1e6, 1e6, "sim_place");
      if (!h) return error_json(h.error().code, h.error().message);
      hal::Pose2D pose{*x, *y, *h * M_PI / 180.0};
      if (auto p = sim_->place(pose); !p) return error_json("bad_field", "sim_place: " + p.error().message);
      // place() releases the bumpers; the next tick reads that, but a reset
      // sent before it must not be refused on the stale frame.
      frame_.bumper_bits = 0;
      limiter_.reset();
      return Json{{"x", *x}, {"y", *y}, {"heading_deg", *h}};
    }
    if (t == "sim_noise") {
      auto s = proto::get_number(r.body, "scale", 0.0, 100.0, "sim_noise");
      if (!s) return error_json(s.error().code, s.error().message);
      sim_->set_noise_scale(*s);
      return Json{{"scale", *s}};
    }
    if (t == "sim_reseed") {
      auto s = proto::get_uint(r.body, "seed", proto::kMaxJsonInteger, "sim_reseed");
      if (!s) return error_json(s.error().code, s.error().message);
      sim_->reseed(*s);
      return Json{{"seed", *s}};
    }
  }
  return error_json("unknown_type", "no request '" + t + "'");
}

Json Supervisor::set_mode(const Json& body) {
  auto name = proto::get_string(body, "mode", 24, "set_mode");
  if (!name) return error_json(name.error().code, name.error().message);
  const std::string previous(current_name());
  if (*name == "estop" || *name == "fault") {
    return error_json("illegal_transition", "set_mode cannot enter " + *name + " (use the estop request)");
  }
  Mode* next = modes_.find(*name);
  if (next == nullptr) {
    std::string known;
    for (const auto& n : modes_.names()) known += (known.empty() ? "" : ", ") + n;
    return error_json("bad_field", "set_mode.mode: unknown mode '" + *name + "' (known: " + known + ")");
  }
  if (safety_ != SafetyState::normal) {
    return error_json("illegal_transition", previous + " -> " + *name + " is not allowed: send reset first");
  }
  if (next != mode_) {
    if (auto e = next->enter(learner_); !e) return error_json(e.error().code, e.error().message);
    if (next->name() == "teleop" || !next->moves()) {
      need_neutral_ = true;
      stop_seq_ = input_.seq;
    }
    if (!next->moves()) zero_now();
    change_mode(next, ModeReason::request);
  }
  return Json{{"mode", std::string(current_name())}, {"previous", previous}};
}

Json Supervisor::set_learning(const Json& body) {
  auto on = proto::get_bool(body, "on", "set_learning");
  if (!on) return error_json(on.error().code, on.error().message);
  // Optional teaching perturbation fields (PROTOCOL.md section 7): all are
  // checked before anything changes.
  TeachingConfig next = teaching_.settings();
  bool changed = false;
  if (proto::has(body, "perturb_turn")) {
    auto v = proto::get_number(body, "perturb_turn", 0.0, TeachingConfig::kMaxFraction, "set_learning");
    if (!v) return error_json(v.error().code, v.error().message);
    next.perturb_turn = *v;
    changed = true;
  }
  if (proto::has(body, "perturb_tau_s")) {
    auto v = proto::get_number(body, "perturb_tau_s", 0.0, TeachingConfig::kMaxTauS, "set_learning");
    if (!v) return error_json(v.error().code, v.error().message);
    if (!(*v > 0.0)) return error_json("bad_field", "set_learning.perturb_tau_s: must be > 0 s, got 0");
    next.perturb_tau_s = *v;
    changed = true;
  }
  if (body.contains("perturb_max")) {
    if (body["perturb_max"].is_null()) {
      next.perturb_max.reset();  // back to the default, 2.5 x perturb_turn (at most 0.5)
    } else {
      auto v = proto::get_number(body, "perturb_max", 0.0, TeachingConfig::kMaxFraction, "set_learning");
      if (!v) return error_json(v.error().code, v.error().message);
      next.perturb_max = *v;
    }
    changed = true;
  }
  if (proto::has(body, "perturb_seed")) {
    auto v = proto::get_uint(body, "perturb_seed", proto::kMaxJsonInteger, "set_learning");
    if (!v) return error_json(v.error().code, v.error().message);
    next.perturb_seed = *v;
    changed = true;
  }
  if (auto c = check_teaching(next); !c) return error_json("bad_field", "set_learning." + c.error().message);
  learning_ = *on;
  spdlog::info("learning {}", learning_ ? "on" : "off");
  if (changed) {
    teaching_.configure(next);
    ++snapshot_.teaching.changes;  // the store records the new settings (obms/recording.cpp)
    spdlog::info("teaching perturbation: perturb_turn {}, perturb_tau_s {} s, perturb_max {}, seed {} ({:.3f} rad/s sigma)",
                 next.perturb_turn, next.perturb_tau_s, next.effective_max(), next.perturb_seed,
                 teaching_.sigma_rad_s());
  }
  refresh_snapshot_state();
  return Json{{"learning", learning_}, {"teaching", teaching_json(snapshot_)}};
}

Json Supervisor::reset_request() {
  if (safety_ == SafetyState::estop) {
    if (frame_.bumper_bits != 0) {
      return error_json("bumper_pressed", "a bumper is still pressed (bits " + std::to_string(frame_.bumper_bits) +
                                              "): free the robot before reset");
    }
    if (robot_.reset_emergency_stop() != hal::Status::ok) {
      return error_json("hal_fault", "the board refused to clear the emergency stop");
    }
  } else if (safety_ == SafetyState::fault) {
    (void)robot_.reset_emergency_stop();
    if (robot_.state() == hal::State::inactive) {
      if (auto a = robot_.activate(); !a) return error_json("hal_fault", a.error().message);
    }
    hal::SensorFrame probe;
    if (robot_.read(clock_.now(), probe) != hal::Status::ok) {
      return error_json("hal_fault", std::string("the HAL still fails: ") + std::string(snapshot_.fault.view()));
    }
    snapshot_.fault.set("");
  } else {
    return Json{{"mode", std::string(current_name())}};
  }
  const std::string_view before = current_name();
  safety_ = SafetyState::normal;
  mode_ = modes_.find("idle");
  need_neutral_ = true;
  stop_seq_ = input_.seq;
  limiter_.reset();
  snapshot_.previous_mode.set(before);
  snapshot_.mode.set("idle");
  snapshot_.mode_reason = ModeReason::reset;
  ++snapshot_.mode_changes;
  spdlog::info("mode {} -> idle (reset)", before);
  if (mode_callback_) mode_callback_("idle");
  return Json{{"mode", "idle"}};
}

Json Supervisor::model_object() const {
  return Json{{"units", learner_.units()},
              {"inputs", learner_.network_inputs()},
              {"outputs", 2},
              {"observations", learner_.observations()},
              {"samples_used", learner_.samples_used()},
              {"kept_samples", learner_.model().network.kept_samples()},
              {"preset", config_.learning.preset},
              {"mirror", learner_.model().mirror.enabled()},
              {"input_kind", learner_.input_kind()},
              {"name", model_name_.empty() ? Json(nullptr) : Json(model_name_)}};
}

void Supervisor::stop() noexcept {
  zero_now();
  if (robot_.state() == hal::State::active) (void)robot_.deactivate();
}

}  // namespace obms
