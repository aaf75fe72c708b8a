// The paper's experiments (section 4) against a real obms over TCP: teach,
// trial, judge, report. Over 500 lines because the protocol of a run (the
// demonstrations, corrections, trials and their report) is one sequence;
// the judge, the route tracking, the virtual operator and the daemon process
// are already files of their own.

#include "tools/experiment/experiment.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>

#include "proto/client.hpp"
#include "store/episode_report.hpp"
#include "tools/experiment/daemon_process.hpp"

namespace experiment {
namespace {

namespace fs = std::filesystem;
using proto::Json;

constexpr std::chrono::milliseconds kTickTimeout{20000};

common::Error bad_argument(const std::string& what) { return common::fail("bad_argument", what); }

// A directory removed on destruction when we created it.
class WorkDir {
 public:
  static common::Result<WorkDir> make(const std::string& wanted) {
    std::error_code ec;
    if (!wanted.empty()) {
      fs::create_directories(wanted, ec);
      if (ec) return common::fail("io", "cannot create work dir " + wanted + ": " + ec.message());
      return WorkDir(fs::absolute(wanted).string(), false);
    }
    std::string tmpl = (fs::temp_directory_path() / "obms-experiment-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) return common::fail("io", "cannot create a temporary directory in /tmp");
    return WorkDir(tmpl, true);
  }
  WorkDir(WorkDir&& o) noexcept : path_(std::move(o.path_)), owned_(o.owned_) { o.owned_ = false; }
  WorkDir& operator=(WorkDir&&) = delete;
  WorkDir(const WorkDir&) = delete;
  WorkDir& operator=(const WorkDir&) = delete;
  ~WorkDir() {
    if (owned_) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] bool owned() const noexcept { return owned_; }

 private:
  WorkDir(std::string p, bool owned) : path_(std::move(p)), owned_(owned) {}
  std::string path_;
  bool owned_;
};

// TOML basic string.
std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

// "name=value" -> (name, TOML value): a number as is, a word quoted.
std::optional<std::pair<std::string, std::string>> parse_ran_setting(const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == kv.size()) return std::nullopt;
  const std::string name = kv.substr(0, eq);
  const std::string value = kv.substr(eq + 1);
  if (name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos) return std::nullopt;
  char* end = nullptr;
  (void)std::strtod(value.c_str(), &end);
  if (end != nullptr && *end == '\0') return std::make_pair(name, value);
  if (value.find_first_not_of("abcdefghijklmnopqrstuvwxyz_") != std::string::npos) return std::nullopt;
  return std::make_pair(name, toml_string(value));
}

// "echo.name=value" / "traction.name=value" -> (table, name, TOML value):
// a number or true/false; obms checks the name and the value.
struct SimSetting {
  std::string table;
  std::string name;
  std::string value;
};
std::optional<SimSetting> parse_sim_setting(const std::string& kv) {
  const auto eq = kv.find('=');
  const auto dot = kv.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || eq + 1 == kv.size()) return std::nullopt;
  SimSetting out{kv.substr(0, dot), kv.substr(dot + 1, eq - dot - 1), kv.substr(eq + 1)};
  if (out.table != "echo" && out.table != "traction") return std::nullopt;
  if (out.name.empty() || out.name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos)
    return std::nullopt;
  if (out.value == "true" || out.value == "false") return out;
  char* end = nullptr;
  (void)std::strtod(out.value.c_str(), &end);
  if (end == nullptr || *end != '\0') return std::nullopt;
  return out;
}

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  // splitmix64 over the parts: independent streams per run.
  std::uint64_t z = seed;
  for (std::uint64_t part : {a, b, c}) {
    z += 0x9e3779b97f4a7c15ULL + part;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
  }
  return z & proto::kMaxJsonInteger;
}

std::string default_obms_binary() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) return (self.parent_path() / "obms").string();
  return "build/bin/obms";
}

sim::Pose truth_pose(const proto::Telemetry& t) {
  if (!t.truth) return {};
  return {t.truth->x_m, t.truth->y_m, t.truth->heading_deg / kDegPerRad};
}

/// A world and the file it was read from (obms is given the file).
struct WorldFile {
  sim::World world;
  std::string path;
};

class Runner {
 public:
  /// Every world is read before the run (run_experiment), so a bad file is
  /// reported before any teaching.
  Runner(const ExperimentConfig& config, WorldFile home, std::vector<WorldFile> teach_worlds,
         std::vector<WorldFile> test_worlds, WorkDir& dir)
      : config_(config),
        home_(std::move(home)),
        teach_worlds_(std::move(teach_worlds)),
        test_worlds_(std::move(test_worlds)),
        here_(&home_),
        dir_(dir),
        track_(RouteTrack::from_world(home_.world)) {}
  // here_ points into this object's own worlds.
  Runner(const Runner&) = delete;
  Runner& operator=(const Runner&) = delete;

  common::Result<Report> run();

 private:
  common::Result<void> start_daemon(const std::string& load_model);
  common::Result<Json> request(const char* type, Json fields = Json::object());
  common::Result<proto::Telemetry> step(const std::optional<rcss::WheelCommand>& cmd);
  common::Result<void> ensure_idle();
  common::Result<void> begin_episode(const char* kind, const std::string& note);
  common::Result<void> end_episode(const char* outcome, const std::string& reason);
  common::Result<void> consolidate();
  common::Result<RunRecord> run_one(const std::string& kind, int round, int index, const sim::Pose& start);
  common::Result<RoundResult> evaluate(int round, const std::vector<sim::Pose>& starts, const std::string& kind);
  common::Result<std::vector<sim::Pose>> demonstrate(int first_index);
  common::Result<void> save_carried();
  common::Result<void> enter(const WorldFile& next);
  common::Result<void> test_in(const WorldFile& test, const std::vector<sim::Pose>& demo_starts);
  double time_limit_for(const sim::Pose& start) const;

  const ExperimentConfig& config_;
  const WorldFile home_;
  const std::vector<WorldFile> teach_worlds_;
  const std::vector<WorldFile> test_worlds_;
  const WorldFile* here_;  // the world obms runs now: home_ or one of the lists
  WorkDir& dir_;
  RouteTrack track_;
  std::unique_ptr<DaemonProcess> daemon_;
  std::unique_ptr<proto::Client> client_;
  std::optional<rcss::TeleopMapping> mapping_;
  std::vector<double> sonar_angles_deg_;
  proto::Telemetry last_;
  std::uint64_t ticks_ = 0;
  double sim_s_ = 0.0;  // simulated time stepped, over daemon restarts
  std::uint64_t learned_ = 0;  // ticks on which obms trained the network
  int restarts_ = 0;
  std::optional<EpisodeEntry> episode_;  // the episode open in obms, as the runner records it
  Report report_;
};

common::Result<void> Runner::start_daemon(const std::string& load_model) {
  client_.reset();
  daemon_.reset();
  const std::string config_path = dir_.path() + "/obms.toml";
  {
    std::ofstream out(config_path);
    out << obms_config_text(config_, dir_.path() + "/models", load_model, fs::absolute(here_->path).string());
    if (!out) return common::fail("io", "cannot write " + config_path);
  }
  std::error_code ec;
  fs::create_directories(dir_.path() + "/models", ec);
  std::vector<std::string> args{"--config", config_path};
  if (!config_.db_path.empty()) args.insert(args.end(), {"--db", fs::absolute(config_.db_path).string()});
  const std::string binary = config_.obms_binary.empty() ? default_obms_binary() : config_.obms_binary;
  const std::string log = dir_.path() + "/obms" + (restarts_ == 0 ? "" : "-" + std::to_string(restarts_)) + ".log";
  auto d = DaemonProcess::start(binary, args, log, std::chrono::seconds(20));
  if (!d) return d.error();
  daemon_ = std::move(*d);

  proto::ClientOptions options;
  options.port = daemon_->port();
  options.role = proto::Role::control;
  options.name = "experiment-operator";
  options.timeout = std::chrono::milliseconds(20000);
  auto c = proto::Client::connect(options);
  if (!c) return common::fail(c.error().code, "cannot connect to obms on port " + std::to_string(options.port) + ": " +
                                                  c.error().message);
  client_ = std::move(*c);
  const proto::Welcome& w = client_->welcome();
  if (!w.simulated || w.clock != "lockstep") {
    return common::fail("daemon", "obms is not simulated with the lock-step clock (clock " + w.clock + ")");
  }
  sonar_angles_deg_.clear();
  if (w.raw.contains("robot") && w.raw["robot"].contains("sonar_angles_deg")) {
    for (const auto& a : w.raw["robot"]["sonar_angles_deg"]) sonar_angles_deg_.push_back(a.get<double>());
  }
  rcss::TeleopConfig teleop;
  teleop.geometry.wheel_radius_m = w.wheel_radius_m;
  teleop.geometry.wheel_base_m = w.wheel_base_m;
  teleop.limits.max_wheel_rad_s = w.max_wheel_speed_rad_s;
  if (auto v = rcss::validate(teleop); !v) return common::fail("daemon", "robot from welcome: " + v.error().message);
  mapping_.emplace(teleop);

  auto en = request("lockstep", Json{{"enable", true}});
  if (!en) return en.error();
  last_.tick = (*en)["tick"].get<std::uint64_t>();
  // First observation: let one tick run.
  auto t = step(std::nullopt);
  if (!t) return t.error();
  return {};
}

common::Result<Json> Runner::request(const char* type, Json fields) {
  auto r = client_->request(type, std::move(fields));
  if (!r) return common::fail(r.error().code, std::string("obms request '") + type + "': " + r.error().code + ": " +
                                                  r.error().message);
  return r;
}

common::Result<proto::Telemetry> Runner::step(const std::optional<rcss::WheelCommand>& cmd) {
  if (cmd) {
    if (auto d = client_->drive(cmd->left_rad_s, cmd->right_rad_s); !d) return d.error();
  }
  if (auto s = client_->step(last_.tick); !s) return s.error();
  auto t = client_->telemetry_after(last_.tick, kTickTimeout);
  if (!t) {
    return common::fail("timeout", "no telemetry for tick " + std::to_string(last_.tick + 1) + " from obms (log: " +
                                       tail_of_file(dir_.path() + "/obms.log", 3) + ")");
  }
  if (!t->truth) return common::fail("daemon", "telemetry without a ground-truth pose: not a simulated backend");
  const std::uint32_t units_before = last_.units;
  last_ = std::move(*t);
  if (episode_ && episode_->kind == "trial" && last_.episode && last_.episode->kind == "correction") {
    // The operator's first intervention of a correction run took the trial
    // over on this tick (obms ended it, failed, and began a correction that
    // learns from this tick on).
    EpisodeEntry trial = *episode_;
    trial.end_tick = last_.tick - 1;
    trial.units_end = units_before;
    trial.outcome = "failure";
    trial.reason = "takeover";
    report_.episodes.push_back(trial);
    EpisodeEntry next;
    next.session = trial.session;
    next.id = last_.episode->id;
    next.kind = "correction";
    next.parent = trial.id;
    next.start_tick = last_.tick;
    next.units_start = units_before;
    episode_ = next;
  }
  ++ticks_;
  sim_s_ += 1.0 / config_.rate_hz;
  if (last_.learning && last_.operator_cmd_rad_s) {
    ++learned_;
    if (report_.growth.empty() || report_.growth.back()[1] != last_.units) {
      report_.growth.push_back({static_cast<double>(learned_), static_cast<double>(last_.units)});
    }
  }
  return last_;
}

common::Result<void> Runner::ensure_idle() {
  if (last_.mode == "estop" || last_.mode == "fault") {
    auto r = client_->request("reset", Json::object());
    if (!r && r.error().code == "bumper_pressed") {
      // The robot rests against an obstacle and nothing in the protocol can
      // lift it (see the report): save the network, restart obms with it.
      auto saved = request("model_save", Json{{"name", "recover.json"}});
      if (!saved) return saved.error();
      ++restarts_;
      return start_daemon(last_.units > 0 ? "recover.json" : "");
    }
    if (!r) return common::fail(r.error().code, "obms reset: " + r.error().message);
  }
  if (last_.mode != "idle") {
    if (auto m = request("set_mode", Json{{"mode", "idle"}}); !m) return m.error();
  }
  return {};
}

common::Result<void> Runner::begin_episode(const char* kind, const std::string& note) {
  auto r = request("episode_start", Json{{"kind", kind}, {"note", note}});
  if (!r) return r.error();
  EpisodeEntry e;
  e.session = last_.session_id;
  e.id = (*r)["episode"]["id"].get<std::uint64_t>();
  e.kind = kind;
  e.start_tick = last_.tick + 1;  // requests run between ticks: the next one is its first
  e.units_start = last_.units;
  episode_ = e;
  return {};
}

common::Result<void> Runner::end_episode(const char* outcome, const std::string& reason) {
  Json fields{{"outcome", outcome}};
  if (!reason.empty()) fields["reason"] = reason;
  if (auto r = request("episode_end", std::move(fields)); !r) return r.error();
  if (!episode_) return common::fail("internal", "episode_end without an episode the runner started");
  EpisodeEntry e = std::move(*episode_);
  episode_.reset();
  e.end_tick = last_.tick;
  e.units_end = last_.units;
  e.outcome = outcome;
  e.reason = reason.empty() ? "operator" : reason;
  report_.episodes.push_back(std::move(e));
  return {};
}

// The refit over the kept samples, in idle (obms allows it only there). A
// learner that keeps no samples (the paper's preset) answers no_samples:
// nothing to refit, and that is not an error of the experiment.
common::Result<void> Runner::consolidate() {
  if (!config_.consolidate || last_.units == 0) return {};
  if (auto r = ensure_idle(); !r) return r.error();
  auto r = client_->request("model_consolidate", Json::object());
  if (!r) {
    if (r.error().code == "no_samples") return {};
    return common::fail(r.error().code, "obms request 'model_consolidate': " + r.error().code + ": " + r.error().message);
  }
  ++report_.consolidations;
  return {};
}

double Runner::time_limit_for(const sim::Pose& start) const {
  if (config_.time_limit_s > 0.0) return config_.time_limit_s;
  const double s0 = track_.start_s(start);
  return TrialJudge::default_time_limit_s(track_.finish_s(s0) - s0, config_.operator_options.cruise_m_s);
}

common::Result<RunRecord> Runner::run_one(const std::string& kind, int round, int index, const sim::Pose& start) {
  RunRecord rec;
  rec.kind = kind;
  rec.world = here_->world.name;
  rec.round = round;
  rec.index = index;
  rec.start = start;
  if (auto r = ensure_idle(); !r) return r.error();
  const std::uint64_t kind_code = kind == "demo" ? 1 : kind == "correction" ? 2 : kind == "trial" ? 3 : 4;
  const std::uint64_t run_seed = mix_seed(config_.seed, kind_code, static_cast<std::uint64_t>(round),
                                          static_cast<std::uint64_t>(index));
  if (auto r = request("sim_reseed", Json{{"seed", run_seed}}); !r) return r.error();
  const bool evaluation = kind == "trial" || kind == "test";
  if (auto r = request("sim_noise", Json{{"scale", evaluation ? config_.noise : config_.demo_noise}}); !r)
    return r.error();
  const Json start_pose{{"x", start.x_m}, {"y", start.y_m}, {"heading_deg", start.heading_rad * kDegPerRad}};
  if (auto r = request("sim_place", start_pose); !r) return r.error();
  // The daemon's estimate does not know the robot was carried: tell it, so
  // that the episode's start pose and path (obms-store report, from the
  // odometry) are in the world's frame, as the runner's own paths are. Only
  // telemetry's pose changes; nothing learned or driven depends on it.
  if (auto r = request("odometry_reset", start_pose); !r) return r.error();
  if (auto r = request("set_learning", Json{{"on", false}}); !r) return r.error();

  const bool demo = kind == "demo";
  const bool correction = kind == "correction";
  // Each run is an episode (PROTOCOL.md section 7.2), started and ended by
  // the requests `rcss teach` sends, so that a simulated study and one on
  // the real robot record the same thing; obms applies the kind's mode and
  // learning flag. The order of the requests and ticks is the one the
  // runner used before episodes, so every seeded result is unchanged.
  const std::string note = "experiment " + kind + " round " + std::to_string(round) + " #" + std::to_string(index);
  if (demo) {
    // Teleop waits for a neutral command after entering it; give it with
    // learning off so that standing still is never taught, then start the
    // demonstration (learning on from its first tick).
    if (auto r = request("set_mode", Json{{"mode", "teleop"}}); !r) return r.error();
    if (auto t = step(rcss::WheelCommand{0.0, 0.0}); !t) return t.error();
    if (auto e = begin_episode("demonstration", note); !e) return e.error();
    // A perturbed demonstration gets its own perturbation stream, so that it
    // does not depend on how long the demonstrations before it were.
    if (config_.perturb_turn > 0.0) {
      if (auto r = request("set_learning", Json{{"on", true}, {"perturb_seed", mix_seed(run_seed, 17, 0, 0)}}); !r)
        return r.error();
    }
  } else {
    // A trial (a correction run starts as one: its first intervention is
    // the takeover that turns the rest into a correction, learned).
    auto started = begin_episode("trial", note);
    if (!started) {
      if (started.error().code == "no_model") {
        // An empty network cannot drive: the robot stays where it is, and
        // obms opened no episode.
        auto t = step(std::nullopt);
        if (!t) return t.error();
        TrialJudge judge(track_, here_->world.goal, config_.judge_options);
        judge.reset(start, last_.t_s);
        rec.verdict = judge.update(last_.t_s, truth_pose(last_), false);
        rec.verdict.done = true;
        rec.verdict.reason = "no_model";
        rec.path.push_back({last_.truth->x_m, last_.truth->y_m});
        return rec;
      }
      return started.error();
    }
    if (correction) {
      // A neutral command (not a takeover), then let it expire before the
      // network drives.
      if (auto t = step(rcss::WheelCommand{0.0, 0.0}); !t) return t.error();
      const int expire = static_cast<int>(std::ceil(0.2 * config_.rate_hz)) + 1;
      for (int i = 0; i < expire; ++i) {
        if (auto s = step(std::nullopt); !s) return s.error();
      }
    } else {
      // The telemetry in hand predates the mode change: observe one tick.
      if (auto t = step(std::nullopt); !t) return t.error();
    }
  }

  OperatorOptions op_options = config_.operator_options;
  op_options.period_s = 1.0 / config_.rate_hz;
  VirtualOperator op(track_, *mapping_, op_options);
  op.reset(start, mix_seed(run_seed, 7, 0, 0));
  op.set_goal(here_->world.goal);
  JudgeOptions judge_options = config_.judge_options;
  judge_options.time_limit_s = time_limit_for(start);
  if ((demo || correction) && config_.demo_finish_m >= 0.0) judge_options.finish_tolerance_m = config_.demo_finish_m;
  if (demo && config_.demo_end == "stop") {
    // The demonstration ends where the person has stopped the robot: the
    // neutral stick held for stop_hold_s is taught (the arrival).
    judge_options.require_stop = true;
    judge_options.stop_s = config_.stop_hold_s;
  } else if (demo && config_.demo_end == "enter") {
    judge_options.require_stop = false;
    judge_options.finish_tolerance_m = here_->world.goal.radius_m;  // in the circle = at the finish
  }
  TrialJudge judge(track_, here_->world.goal, judge_options);
  judge.reset(start, last_.t_s);
  StrayMonitor stray(track_, config_.stray_options, op_options.period_s);
  stray.reset(judge.start_s_m());

  std::vector<double> sonar;
  for (;;) {
    const sim::Pose pose = truth_pose(last_);
    if (config_.record_paths) rec.path.push_back({last_.truth->x_m, last_.truth->y_m});
    const bool contact = last_.bumpers != 0 || last_.estop || last_.mode == "estop";
    const Verdict& v = judge.update(last_.t_s, pose, contact);
    if (v.done) break;
    if (demo && config_.demo_seconds > 0.0 && v.time_s >= config_.demo_seconds) {
      rec.verdict = v;
      rec.verdict.done = true;
      rec.verdict.reason = "demo_cut";
      break;
    }
    if (last_.mode != (demo ? "teleop" : "autonomous")) {
      return common::fail("daemon", "obms left " + std::string(demo ? "teleop" : "autonomous") + " for " + last_.mode +
                                        " during a " + kind + " run");
    }
    std::optional<rcss::WheelCommand> cmd;
    if (demo) {
      cmd = op.command(pose);
    } else if (correction) {
      if (stray.update(pose, last_.sonar_m, sonar_angles_deg_)) {
        cmd = op.command(pose);
        rec.intervention_s += op_options.period_s;
      } else {
        op.observe(pose);
      }
    }
    auto t = step(cmd);
    if (!t) return t.error();
  }
  if (rec.verdict.reason != "demo_cut") rec.verdict = judge.verdict();
  rec.takeovers = stray.takeovers();
  // episode_end stops the robot (idle, unless it is in estop) and turns
  // learning off; the outcome is the judge's.
  if (auto e = end_episode(rec.verdict.success ? "success" : "failure", rec.verdict.reason); !e) return e.error();
  rec.units_after = last_.units;
  rec.samples_after = learned_;
  return rec;
}

common::Result<RoundResult> Runner::evaluate(int round, const std::vector<sim::Pose>& starts, const std::string& kind) {
  RoundResult res;
  res.round = round;
  res.units = last_.units;
  res.samples = learned_;
  int successes = 0;
  double progress = 0.0;
  double stop_distance = 0.0;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    auto rec = run_one(kind, round, static_cast<int>(i), starts[i]);
    if (!rec) return rec.error();
    successes += rec->verdict.success ? 1 : 0;
    if (rec->verdict.success) stop_distance += rec->verdict.goal_distance_m;
    res.collisions += rec->verdict.collision ? 1 : 0;
    progress += rec->verdict.progress;
    report_.runs.push_back(std::move(*rec));
  }
  if (!starts.empty()) {
    res.success_rate = static_cast<double>(successes) / static_cast<double>(starts.size());
    res.mean_progress = progress / static_cast<double>(starts.size());
  }
  if (successes > 0) res.mean_stop_distance_m = stop_distance / successes;
  return res;
}

// K demonstrations in the world obms runs now, from its starts in order
// (cycled). Their indices start at first_index, so that demonstrations in
// several worlds each have their own simulator and perturbation seed.
common::Result<std::vector<sim::Pose>> Runner::demonstrate(int first_index) {
  std::vector<sim::Pose> starts;
  for (int k = 0; k < config_.demos; ++k) {
    const sim::Pose start = here_->world.starts[static_cast<std::size_t>(k) % here_->world.starts.size()];
    starts.push_back(start);
    auto rec = run_one("demo", 0, first_index + k, start);
    if (!rec) return rec.error();
    report_.runs.push_back(std::move(*rec));
  }
  return starts;
}

// The network taught so far, for enter(): the model file carries the units,
// the weights and the kept samples, so teaching, consolidation and trials go
// on where they stopped. Saved once per change of the network, not per world.
common::Result<void> Runner::save_carried() {
  if (last_.units == 0) return {};
  if (auto r = ensure_idle(); !r) return r.error();
  if (auto saved = request("model_save", Json{{"name", "carried.json"}}); !saved) return saved.error();
  return {};
}

// Runs obms again in another world with the network of the last save_carried().
common::Result<void> Runner::enter(const WorldFile& next) {
  here_ = &next;
  track_ = RouteTrack::from_world(here_->world);
  ++restarts_;
  return start_daemon(last_.units > 0 ? "carried.json" : "");
}

common::Result<void> Runner::test_in(const WorldFile& test, const std::vector<sim::Pose>& demo_starts) {
  if (auto s = enter(test); !s) return s.error();
  const auto starts = perturbed_starts(here_->world, config_.trials, config_.start_jitter_m, config_.start_jitter_deg,
                                       mix_seed(config_.seed, 11, 0, 0), demo_starts);
  const int round = report_.rounds.empty() ? 0 : report_.rounds.back().round;
  const std::size_t first_run = report_.runs.size();
  auto res = evaluate(round, starts, "test");
  if (!res) return res.error();
  for (std::size_t i = first_run; i < report_.runs.size(); ++i) report_.runs[i].test = static_cast<int>(report_.tests.size());
  report_.tests.push_back(TestResult{here_->world.name, test.path, *res});
  return {};
}

common::Result<Report> Runner::run() {
  const auto wall0 = std::chrono::steady_clock::now();
  report_.world = here_->world.name;
  report_.world_file = config_.world_path;
  report_.demos = config_.demos;
  report_.inputs = config_.inputs;
  report_.compass_encoding = config_.compass_encoding;
  report_.compass_reference = config_.compass_reference;
  report_.preset = config_.preset;
  report_.ran_set = config_.ran_set;
  report_.mirror = config_.mirror;
  report_.realistic = config_.realistic;
  report_.sim_set = config_.sim_set;
  report_.sonar_horizon_m = config_.sonar_horizon_m;
  report_.progress_m = config_.progress_m;
  report_.stop_output_threshold = config_.stop_output_threshold;
  report_.learn_target = config_.learn_target.empty() ? "limited" : config_.learn_target;
  report_.learn_kernel = config_.learn_kernel.empty() ? "auto" : config_.learn_kernel;
  report_.perturb_turn = config_.perturb_turn;
  report_.perturb_tau_s = config_.perturb_tau_s;
  report_.rate_hz = config_.rate_hz;
  report_.seed = config_.seed;
  report_.noise = config_.noise;
  report_.demo_noise = config_.demo_noise;
  report_.demo_finish_m =
      config_.demo_finish_m >= 0.0 ? config_.demo_finish_m : config_.judge_options.finish_tolerance_m;
  report_.finish_slowdown_m = config_.operator_options.finish_slowdown_m;
  report_.operator_kind = config_.operator_kind;
  report_.demo_end = config_.demo_end;
  report_.require_stop = config_.judge_options.require_stop;

  if (auto s = start_daemon(""); !s) return s.error();

  auto home_demos = demonstrate(0);
  if (!home_demos) return home_demos.error();
  const std::vector<sim::Pose> demo_starts = std::move(*home_demos);
  for (std::size_t w = 0; w < teach_worlds_.size(); ++w) {
    if (auto s = save_carried(); !s) return s.error();
    if (auto s = enter(teach_worlds_[w]); !s) return s.error();
    report_.teach_worlds.push_back(here_->world.name);
    if (auto d = demonstrate(static_cast<int>(w + 1) * config_.demos); !d) return d.error();
  }
  if (!teach_worlds_.empty()) {
    if (auto s = save_carried(); !s) return s.error();
    if (auto s = enter(home_); !s) return s.error();
  }
  if (auto c = consolidate(); !c) return c.error();
  report_.units_after_demos = last_.units;
  report_.samples_after_demos = learned_;
  if (auto info = request("model_info"); info && info->contains("samples_used")) {
    report_.samples_used_after_demos = (*info)["samples_used"].get<std::uint64_t>();
  }
  if (last_.units > 0) {
    auto saved = request("model_save", Json{{"name", here_->world.name + ".json"}});
    if (!saved) return saved.error();
    if (!dir_.owned()) report_.model_path = (*saved)["path"].get<std::string>();
  }

  const auto trial_starts = perturbed_starts(here_->world, config_.trials, config_.start_jitter_m, config_.start_jitter_deg,
                                             mix_seed(config_.seed, 11, 0, 0), demo_starts);
  auto first = evaluate(0, trial_starts, "trial");
  if (!first) return first.error();
  report_.rounds.push_back(*first);

  for (int round = 1; round <= config_.interventions; ++round) {
    if (report_.rounds.back().success_rate >= 1.0) break;  // nothing left to correct
    // Corrections from other perturbed starts than the evaluation's, so the
    // evaluation stays held out.
    const auto correction_starts =
        perturbed_starts(here_->world, std::max(config_.trials, 1), config_.start_jitter_m, config_.start_jitter_deg,
                         mix_seed(config_.seed, 13, static_cast<std::uint64_t>(round), 0), demo_starts);
    for (std::size_t i = 0; i < correction_starts.size(); ++i) {
      auto rec = run_one("correction", round, static_cast<int>(i), correction_starts[i]);
      if (!rec) return rec.error();
      report_.runs.push_back(std::move(*rec));
    }
    if (auto c = consolidate(); !c) return c.error();
    if (last_.units > 0 && !dir_.owned()) {
      auto saved = request("model_save", Json{{"name", here_->world.name + "-round" + std::to_string(round) + ".json"}});
      if (!saved) return saved.error();
      report_.model_path = (*saved)["path"].get<std::string>();
    }
    auto res = evaluate(round, trial_starts, "trial");
    if (!res) return res.error();
    report_.rounds.push_back(*res);
  }

  if (!test_worlds_.empty()) {
    // Trials do not learn: one save serves every test world.
    if (auto s = save_carried(); !s) return s.error();
    for (const auto& test : test_worlds_) {
      if (auto t = test_in(test, demo_starts); !t) return t.error();
    }
  }
  report_.sim_s = sim_s_;
  report_.ticks = ticks_;
  client_.reset();
  if (daemon_) daemon_->stop();
  report_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return report_;
}

Json pose_json(const sim::Pose& p) {
  auto r3 = [](double v) { return std::round(v * 1000.0) / 1000.0; };
  return Json::array({r3(p.x_m), r3(p.y_m), r3(p.heading_rad * kDegPerRad)});
}

Json trial_json(const RunRecord& r) {
  return Json{{"start", pose_json(r.start)},          {"success", r.verdict.success},
              {"collision", r.verdict.collision},     {"time_s", std::round(r.verdict.time_s * 100.0) / 100.0},
              {"progress", std::round(r.verdict.progress * 1000.0) / 1000.0},
              {"reason", r.verdict.reason},
              {"goal_distance_m", std::round(r.verdict.goal_distance_m * 1000.0) / 1000.0}};
}

// The counts of the runner's own episodes by store::count_episodes, the
// definition `obms-store report` uses: over every session the run recorded
// (obms is restarted after a trial ends against a wall, and each start is a
// session), as `obms-store report FIRST-LAST` reads them. "units" is the
// network's size at the end of the last episode: the runner learns only
// inside episodes.
Json episodes_json(const std::vector<EpisodeEntry>& entries) {
  store::SessionReport r;
  for (const auto& e : entries) {
    if (e.session && (r.sessions.empty() || r.sessions.back() != static_cast<store::SessionId>(*e.session))) {
      r.sessions.push_back(static_cast<store::SessionId>(*e.session));
    }
    store::EpisodeSummary summary;
    store::EpisodeRow& row = summary.row;
    row.id = static_cast<store::EpisodeId>(e.id);
    row.kind = e.kind;
    if (e.parent) row.parent_id = static_cast<store::EpisodeId>(*e.parent);
    row.start_tick = e.start_tick;
    row.end_tick = e.end_tick;
    row.units_start = e.units_start;
    row.units_end = e.units_end;
    row.outcome = e.outcome;
    row.reason = e.reason;
    r.units = e.units_end;
    r.episodes.push_back(std::move(summary));
  }
  r.session = r.sessions.empty() ? 0 : r.sessions.front();
  store::count_episodes(r);
  Json j = Json::parse(store::report_summary_json(r));
  if (r.sessions.empty()) j["session"] = nullptr;
  return j;
}

}  // namespace

std::string obms_config_text(const ExperimentConfig& config, const std::string& model_dir,
                             const std::string& load_model, const std::string& world_file) {
  std::ostringstream out;
  out << "# written by the experiment runner for one run of obms\n"
      << "[server]\nlisten = \"127.0.0.1:0\"\n"
      << "[control]\nrate_hz = " << config.rate_hz << "\nclock = \"lockstep\"\nlockstep_free_run = \"pause\"\n"
      // A short deadman so that the operator's last command of an
      // intervention is not learned for long after the hand-back.
      << "[safety]\ndeadman_s = 0.2\n"
      << "[learning]\ninputs = " << toml_string(config.inputs)
      << "\ncompass_encoding = " << toml_string(config.compass_encoding)
      << "\ncompass_reference = " << toml_string(config.compass_reference)
      << "\nmirror = " << (config.mirror ? "true" : "false") << "\nsonar_horizon_m = " << config.sonar_horizon_m
      << "\n";
  if (config.progress_m > 0.0) out << "progress_m = " << config.progress_m << "\n";
  if (config.stop_output_threshold > 0.0)
    out << "stop_output = true\nstop_threshold = " << config.stop_output_threshold
        << "\nstop_neighbours = " << config.stop_neighbours << "\n";
  if (!config.learn_target.empty()) out << "target = " << toml_string(config.learn_target) << "\n";
  if (!config.learn_kernel.empty()) out << "kernel = " << toml_string(config.learn_kernel) << "\n";
  if (!config.preset.empty() || !config.ran_set.empty()) {
    out << "[learning.ran]\n";
    // The preset first: the single values after it override it.
    if (!config.preset.empty()) out << "preset = " << toml_string(config.preset) << "\n";
    for (const auto& kv : config.ran_set) {
      const auto setting = parse_ran_setting(kv);  // validate() checked it
      if (setting) out << setting->first << " = " << setting->second << "\n";
    }
  }
  // DART-style perturbation while teaching (obms applies it in teleop with
  // learning on only: the demonstrations).
  out << "[teaching]\nperturb_turn = " << config.perturb_turn << "\nperturb_tau_s = " << config.perturb_tau_s
      << "\nperturb_seed = " << (config.seed & proto::kMaxJsonInteger) << "\n";
  out << "[model]\ndir = " << toml_string(model_dir) << "\nload_at_start = " << toml_string(load_model) << "\n"
      << "[hal]\nbackend = \"sim\"\nworld = " << toml_string(world_file)
      << "\nseed = " << (config.seed & proto::kMaxJsonInteger) << "\n"
      << (config.realistic ? "[hal.sim]\nrealistic = true\n" : "");
  for (const char* table : {"echo", "traction"}) {
    bool opened = false;
    for (const auto& kv : config.sim_set) {
      const auto s = parse_sim_setting(kv);  // validate() checked it
      if (!s || s->table != table) continue;
      if (!opened) out << "[hal.sim." << table << "]\n";
      opened = true;
      out << s->name << " = " << s->value << "\n";
    }
  }
  out << "[log]\nlevel = \"info\"\n";
  return out.str();
}

common::Result<void> validate(const ExperimentConfig& c) {
  if (c.world_path.empty()) return bad_argument("--world: a world file is required");
  for (const auto& [flag, files] : {std::pair{"--teach-world", &c.teach_worlds}, std::pair{"--test-world", &c.test_worlds}}) {
    for (const auto& w : *files) {
      if (w.empty()) return bad_argument(std::string(flag) + ": an empty file name in the list (FILE[,FILE...])");
    }
  }
  if (c.demos < 0) return bad_argument("--demos " + std::to_string(c.demos) + ": must be >= 0");
  if (c.trials < 0) return bad_argument("--trials " + std::to_string(c.trials) + ": must be >= 0");
  if (c.interventions < 0) return bad_argument("--interventions " + std::to_string(c.interventions) + ": must be >= 0");
  if (c.inputs != "sonar" && c.inputs != "sonar+compass")
    return bad_argument("--inputs '" + c.inputs + "': must be sonar or sonar+compass");
  if (c.compass_encoding != "raw" && c.compass_encoding != "sincos")
    return bad_argument("--compass '" + c.compass_encoding + "': must be raw or sincos");
  if (c.compass_reference != "world" && c.compass_reference != "start")
    return bad_argument("--compass-reference '" + c.compass_reference + "': must be world or start");
  if (c.compass_reference != "world" && c.inputs == "sonar")
    return bad_argument("--compass-reference " + c.compass_reference + ": needs --inputs sonar+compass");
  if (!(c.noise >= 0.0 && c.noise <= 100.0)) return bad_argument("--noise: must be in [0, 100]");
  if (!(c.demo_noise >= 0.0 && c.demo_noise <= 100.0)) return bad_argument("--demo-noise: must be in [0, 100]");
  if (!(c.rate_hz > 0.0 && c.rate_hz <= 1000.0)) return bad_argument("--rate: must be in (0, 1000] Hz");
  for (const auto& kv : c.sim_set) {
    if (!parse_sim_setting(kv)) {
      return bad_argument("--sim-set '" + kv + "': expected echo.NAME=VALUE or traction.NAME=VALUE with a number or "
                          "true/false (e.g. echo.crosstalk_probability=0); obms checks the name and the value");
    }
  }
  for (const auto& kv : c.ran_set) {
    if (!parse_ran_setting(kv)) {
      return bad_argument("--set '" + kv + "': expected NAME=VALUE, NAME a learn::RanParams field (e.g. eta=0.05, "
                          "criterion=error_norm); obms checks the value");
    }
  }
  if (!c.preset.empty() && (c.preset.size() > 32 || c.preset.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_-") !=
                                                         std::string::npos)) {
    return bad_argument("--preset '" + c.preset + "': must be a preset name (lower-case letters, digits, '_', '-'); "
                        "obms checks that it exists");
  }
  if (!(c.perturb_turn >= 0.0 && c.perturb_turn <= 0.5)) {
    return bad_argument("--perturb-turn: must be in [0, 0.5] (a fraction of the maximum wheel speed; 0 = off)");
  }
  if (!(c.perturb_tau_s > 0.0 && c.perturb_tau_s <= 3600.0)) return bad_argument("--perturb-tau: must be in (0, 3600] s");
  if (!(c.start_jitter_m >= 0.0) || !(c.start_jitter_deg >= 0.0)) return bad_argument("--jitter-m/--jitter-deg: must be >= 0");
  const auto& o = c.operator_options;
  if (!(o.cruise_m_s > 0.0 && o.cruise_m_s <= 0.5)) return bad_argument("--speed: must be in (0, 0.5] m/s (the stick's full scale)");
  if (!(o.stick_noise >= 0.0 && o.stick_noise <= 1.0)) return bad_argument("--stick-noise: must be in [0, 1]");
  if (!(o.stick_noise_tau_s > 0.0)) return bad_argument("--stick-noise-tau: must be > 0 s");
  if (!(o.reaction_delay_s >= 0.0 && o.reaction_delay_s <= 2.0)) return bad_argument("--reaction-delay: must be in [0, 2] s");
  if (!(o.lookahead_m > 0.0 && o.lookahead_m <= 5.0)) return bad_argument("--lookahead: must be in (0, 5] m");
  if (!(o.finish_slowdown_m >= 0.0 && o.finish_slowdown_m <= 5.0)) {
    return bad_argument("--finish-slowdown: must be in [0, 5] m (0 = the operator drives through the goal)");
  }
  if (c.operator_kind != "project" && c.operator_kind != "human")
    return bad_argument("--operator '" + c.operator_kind + "': must be project or human");
  if (c.demo_end != "finish" && c.demo_end != "stop" && c.demo_end != "enter")
    return bad_argument("--demo-end '" + c.demo_end + "': must be finish, stop or enter");
  if (!(c.stop_hold_s > 0.0 && c.stop_hold_s <= 10.0)) return bad_argument("--stop-hold: must be in (0, 10] s");
  if (!(o.stick_lag_s >= 0.0 && o.stick_lag_s <= 2.0)) return bad_argument("--stick-lag: must be in [0, 2] s");
  if (!(o.stick_quantum >= 0.0 && o.stick_quantum <= 0.5)) return bad_argument("--stick-quantum: must be in [0, 0.5]");
  if (!(o.steer_gain_variation >= 0.0 && o.steer_gain_variation < 1.0))
    return bad_argument("--steer-gain-variation: must be in [0, 1)");
  if (!(o.cruise_max_m_s == 0.0 || (o.cruise_max_m_s >= o.cruise_m_s && o.cruise_max_m_s <= 0.5)))
    return bad_argument("--speed-max: must be 0 (fixed speed) or in [--speed, 0.5] m/s");
  if (!(o.reaction_delay_max_s == 0.0 || (o.reaction_delay_max_s >= o.reaction_delay_s && o.reaction_delay_max_s <= 2.0)))
    return bad_argument("--reaction-delay-max: must be 0 (fixed delay) or in [--reaction-delay, 2] s");
  if (!c.learn_target.empty() && c.learn_target != "limited" && c.learn_target != "command")
    return bad_argument("--learn-target '" + c.learn_target + "': must be limited or command");
  if (!c.learn_kernel.empty() && c.learn_kernel != "auto" && c.learn_kernel != "scalar" && c.learn_kernel != "vectorised")
    return bad_argument("--learn-kernel '" + c.learn_kernel + "': must be auto, scalar or vectorised");
  if (!(c.progress_m >= 0.0 && c.progress_m <= 10000.0)) return bad_argument("--progress: must be in [0, 10000] m (0 = off)");
  if (!(c.stop_output_threshold == 0.0 || (c.stop_output_threshold > 0.0 && c.stop_output_threshold < 1.0)))
    return bad_argument("--stop-output: the threshold must be in (0, 1) (0 = no stop output)");
  if (!(c.time_limit_s >= 0.0)) return bad_argument("--time-limit: must be >= 0 s (0 = automatic)");
  if (!(c.demo_seconds >= 0.0)) return bad_argument("--demo-seconds: must be >= 0 s (0 = whole route)");
  if (!(c.demo_finish_m < 0.0 || c.demo_finish_m <= 1.0))
    return bad_argument("--demo-finish: must be in [0, 1] m (how far before the route's end a demonstration stops)");
  return {};
}

std::vector<sim::Pose> perturbed_starts(const sim::World& world, int count, double jitter_m, double jitter_deg,
                                        std::uint64_t seed, const std::vector<sim::Pose>& avoid) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<sim::Pose> out;
  for (int i = 0; i < count; ++i) {
    const sim::Pose base = world.starts[static_cast<std::size_t>(i) % world.starts.size()];
    sim::Pose p = base;
    double scale = 1.0;
    for (int attempt = 0; attempt < 200; ++attempt) {
      if (attempt > 0 && attempt % 50 == 0) scale *= 0.5;  // a tight spot: smaller offsets
      p.x_m = base.x_m + scale * jitter_m * unit(rng);
      p.y_m = base.y_m + scale * jitter_m * unit(rng);
      p.heading_rad = base.heading_rad + scale * jitter_deg / kDegPerRad * unit(rng);
      bool reused = false;
      for (const auto& a : avoid) {
        reused = reused || (std::abs(a.x_m - p.x_m) < 1e-3 && std::abs(a.y_m - p.y_m) < 1e-3 &&
                            std::abs(wrap_pi(a.heading_rad - p.heading_rad)) < 1e-3);
      }
      if (!reused && !world.overlaps({p.x_m, p.y_m}, 0.27)) break;
    }
    out.push_back(p);
  }
  return out;
}

common::Result<Report> run_experiment(const ExperimentConfig& config) {
  if (auto v = validate(config); !v) return v.error();
  // Every world is read now, so that a typo in the last name of a list is
  // reported before minutes of teaching, not after them.
  auto read = [](const std::string& file) -> common::Result<WorldFile> {
    auto w = sim::load_world(file);
    if (!w) return w.error();
    return WorldFile{std::move(*w), file};
  };
  auto home = read(config.world_path);
  if (!home) return home.error();
  std::vector<WorldFile> teach_worlds, test_worlds;
  for (const auto& [files, into] :
       {std::pair{&config.teach_worlds, &teach_worlds}, std::pair{&config.test_worlds, &test_worlds}}) {
    for (const auto& file : *files) {
      auto w = read(file);
      if (!w) return w.error();
      into->push_back(std::move(*w));
    }
  }
  auto dir = WorkDir::make(config.work_dir);
  if (!dir) return dir.error();
  Runner runner(config, std::move(*home), std::move(teach_worlds), std::move(test_worlds), *dir);
  return runner.run();
}

Json to_json(const Report& r) {
  Json trials = Json::array();
  Json runs = Json::array();
  const int last_round = r.rounds.empty() ? 0 : r.rounds.back().round;
  for (const auto& run : r.runs) {
    if (run.kind == "trial" && run.round == last_round) trials.push_back(trial_json(run));
    Json j = trial_json(run);
    j["kind"] = run.kind;
    j["world"] = run.world;
    if (run.test >= 0) j["test"] = run.test;
    j["round"] = run.round;
    j["index"] = run.index;
    j["units_after"] = run.units_after;
    j["samples_after"] = run.samples_after;
    if (run.kind == "correction") {
      j["takeovers"] = run.takeovers;
      j["intervention_s"] = std::round(run.intervention_s * 100.0) / 100.0;
    }
    Json path = Json::array();
    for (const auto& p : run.path) path.push_back({std::round(p[0] * 1000.0) / 1000.0, std::round(p[1] * 1000.0) / 1000.0});
    j["path"] = std::move(path);
    runs.push_back(std::move(j));
  }
  Json rounds = Json::array();
  for (const auto& rr : r.rounds) {
    rounds.push_back(Json{{"round", rr.round},
                          {"units", rr.units},
                          {"samples", rr.samples},
                          {"success_rate", rr.success_rate},
                          {"mean_progress", std::round(rr.mean_progress * 1000.0) / 1000.0},
                          {"collisions", rr.collisions},
                          {"mean_stop_distance_m", std::round(rr.mean_stop_distance_m * 1000.0) / 1000.0}});
  }
  Json tests = Json::array();
  for (std::size_t ti = 0; ti < r.tests.size(); ++ti) {
    const auto& t = r.tests[ti];
    Json trials_j = Json::array();
    for (const auto& run : r.runs) {
      if (run.kind == "test" && run.test == static_cast<int>(ti)) trials_j.push_back(trial_json(run));
    }
    tests.push_back(Json{{"world", t.world},
                         {"world_file", t.world_file},
                         {"units", t.result.units},
                         {"success_rate", t.result.success_rate},
                         {"mean_progress", std::round(t.result.mean_progress * 1000.0) / 1000.0},
                         {"collisions", t.result.collisions},
                         {"trials", std::move(trials_j)}});
  }
  Json growth = Json::array();
  for (const auto& g : r.growth) growth.push_back({static_cast<std::uint64_t>(g[0]), static_cast<std::uint64_t>(g[1])});
  const RoundResult last = r.rounds.empty() ? RoundResult{} : r.rounds.back();
  return Json{{"world", r.world},
              {"world_file", r.world_file},
              {"demos", r.demos},
              {"inputs", r.inputs},
              {"compass_encoding", r.compass_encoding},
              {"compass_reference", r.compass_reference},
              {"learner", r.ran_set.empty() ? Json(r.preset.empty() ? "paper" : r.preset) : Json(r.ran_set)},
              {"preset", r.preset.empty() ? Json(nullptr) : Json(r.preset)},
              {"teaching", Json{{"perturb_turn", r.perturb_turn},
                                {"perturb_tau_s", r.perturb_tau_s},
                                {"demo_finish_m", r.demo_finish_m},
                                {"finish_slowdown_m", r.finish_slowdown_m},
                                {"operator", r.operator_kind},
                                {"demo_end", r.demo_end},
                                {"require_stop", r.require_stop}}},
              {"rate_hz", r.rate_hz},
              {"seed", r.seed},
              {"noise", r.noise},
              {"demo_noise", r.demo_noise},
              {"units", r.rounds.empty() ? r.units_after_demos : last.units},
              {"units_after_demos", r.units_after_demos},
              {"samples_after_demos", r.samples_after_demos},
              {"samples_used_after_demos", r.samples_used_after_demos},
              {"consolidations", r.consolidations},
              {"mirror", r.mirror},
              {"realistic", r.realistic},
              {"sim_set", r.sim_set},
              {"sonar_horizon_m", r.sonar_horizon_m},
              {"progress_m", r.progress_m},
              {"stop_output_threshold", r.stop_output_threshold},
              {"learn_target", r.learn_target},
              {"learn_kernel", r.learn_kernel},
              {"success_rate", last.success_rate},
              {"mean_progress", std::round(last.mean_progress * 1000.0) / 1000.0},
              {"trials", std::move(trials)},
              {"rounds", std::move(rounds)},
              {"runs", std::move(runs)},
              {"tests", std::move(tests)},
              {"teach_worlds", r.teach_worlds},
              {"growth", std::move(growth)},
              {"episodes", episodes_json(r.episodes)},
              {"model_path", r.model_path},
              {"timing", Json{{"wall_s", std::round(r.wall_s * 1000.0) / 1000.0},
                              {"sim_s", std::round(r.sim_s * 100.0) / 100.0},
                              {"ticks", r.ticks}}}};
}

std::string summary_line(const Report& r) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(2);
  out << r.world << " inputs=" << r.inputs;
  if (r.inputs != "sonar") {
    out << "(" << r.compass_encoding << (r.compass_reference == "start" ? ", from start" : "") << ")";
  }
  out << " demos=" << r.demos;
  if (!r.teach_worlds.empty()) out << " (in " << (r.teach_worlds.size() + 1) << " worlds)";
  if (!r.preset.empty()) out << " preset=" << r.preset;
  if (r.perturb_turn > 0.0) out << " perturb=" << r.perturb_turn << "/tau=" << r.perturb_tau_s << "s";
  if (r.finish_slowdown_m > 0.0) out << " slowdown=" << r.finish_slowdown_m << "m";
  if (r.operator_kind != "project") out << " operator=" << r.operator_kind;
  if (r.demo_end != "finish") out << " demo_end=" << r.demo_end;
  if (r.require_stop) out << " arrive=stop";
  if (!r.ran_set.empty()) {
    out << " learner=";
    for (const auto& kv : r.ran_set) out << kv << (&kv == &r.ran_set.back() ? "" : ",");
  }
  if (r.rate_hz != 20.0) out << " rate=" << r.rate_hz << "Hz";
  if (r.mirror) out << " mirror";
  if (r.progress_m > 0.0) out << " progress=" << r.progress_m << "m";
  if (r.stop_output_threshold > 0.0) out << " stop_output=" << r.stop_output_threshold;
  if (r.realistic) out << " realistic";
  for (const auto& kv : r.sim_set) out << " " << kv;
  out << " units=" << r.units_after_demos << " samples=" << r.samples_used_after_demos << "/" << r.samples_after_demos;
  for (const auto& rr : r.rounds) {
    out << " | round " << rr.round << ": units=" << rr.units << " success=" << rr.success_rate
        << " progress=" << rr.mean_progress;
    if (r.require_stop) out << " stop_dist=" << rr.mean_stop_distance_m;
  }
  for (const auto& t : r.tests) {
    out << " | test " << t.world << ": success=" << t.result.success_rate << " progress=" << t.result.mean_progress;
  }
  out << " | " << r.ticks << " ticks, " << r.sim_s << " s simulated in " << r.wall_s << " s";
  return out.str();
}

}  // namespace experiment
