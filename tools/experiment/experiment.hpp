#pragma once
// The paper's experiment (section 4) run end to end against the real obms:
// start build/bin/obms on the simulated backend with the lock-step clock,
// teach it K demonstrations in teleop with learning on (the virtual operator
// drives through the TCP protocol, ground-truth pose from telemetry), save
// the model, then run N autonomous trials from perturbed start poses that no
// demonstration used, judged by TrialJudge. With interventions, up to R
// rounds follow: correction runs in which the operator takes over whenever
// the robot strays (and the network learns the correction), then the same
// N trials again.
//
// With --perturb-turn > 0 obms adds a DART-style turn perturbation to the
// operator's command while it teaches (obms/modes/perturbation.hpp): that is
// the demonstrations (teleop, learning on). Correction runs are autonomous
// runs with operator interventions, which obms never perturbs (only teleop),
// and evaluation trials run with learning off: neither is perturbed. The
// network always learns the operator's own command.
//
// Everything is seeded: the same config gives the same report (same units,
// same outcomes), because the daemon runs lock-step and the operator's
// noise, the start perturbations and the simulator's noise are all seeded.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "sim/world.hpp"
#include "tools/experiment/trial_judge.hpp"
#include "tools/experiment/virtual_operator.hpp"

namespace experiment {

/// Everything an experiment needs (the experiment command's flags).
struct ExperimentConfig {
  std::string world_path;             ///< world file (etc/worlds/*.json)
  int demos = 3;                      ///< K demonstrations, from the world's starts in order (cycled)
  int trials = 10;                    ///< N autonomous trials per evaluation
  std::string inputs = "sonar";       ///< "sonar" or "sonar+compass"
  std::string compass_encoding = "raw";  ///< "raw" (the paper's, default: measured no worse here) or "sincos"
  /// "world" (the paper's: from the world's +x) or "start" (from the
  /// heading where each demonstration or trial began)
  std::string compass_reference = "world";
  std::uint64_t seed = 1;             ///< seeds the simulator, operator and start perturbations
  int interventions = 0;              ///< R correction rounds
  double noise = 1.0;                 ///< sensor noise scale in the trials (1 = the simulator's default)
  double demo_noise = 1.0;            ///< sensor noise scale in demonstrations and corrections
  double demo_seconds = 0.0;          ///< > 0: each demonstration stops after this long (weak teaching, tests)
  /// [m] a demonstration ends this far (arc length) before the route's end,
  /// inside the goal; < 0: the trials' judge_options.finish_tolerance_m
  double demo_finish_m = -1.0;
  double start_jitter_m = 0.15;       ///< [m] trial starts: world start +- this in x and y
  double start_jitter_deg = 10.0;     ///< [deg] trial starts: heading +- this
  double time_limit_s = 0.0;          ///< [s] per run; 0 = TrialJudge::default_time_limit_s
  double rate_hz = 20.0;              ///< control rate of the daemon
  std::string preset = "teach";       ///< [learning.ran] preset = "NAME" (written before ran_set); "" = none (obms's own default, the paper's)
  std::vector<std::string> ran_set;   ///< "NAME=VALUE" overrides of the preset ([learning.ran])
  bool mirror = false;                ///< [learning] mirror: also learn each demonstration mirrored left-right
  bool realistic = false;             ///< [hal.sim] realistic: angle-dependent echoes, cross-talk, wheel slip (sim/README.md)
  /// "echo.NAME=VALUE" / "traction.NAME=VALUE" overrides ([hal.sim.echo],
  /// [hal.sim.traction]; after --realistic, which they override)
  std::vector<std::string> sim_set;
  double sonar_horizon_m = 0.0;       ///< [learning] sonar_horizon_m (0 = the sonars' max range)
  /// [learning] target: "limited" (the command after the motion limits,
  /// obms's default) or "command" (as sent, before issue 28); "" = obms's default
  std::string learn_target;
  /// [learning] kernel: "auto", "scalar" or "vectorised" (learn/kernel.hpp);
  /// "" = obms's default (auto). The paper preset's figures need "scalar"
  std::string learn_kernel;
  double progress_m = 0.0;            ///< [learning] progress_m: the distance driven as an input, scaled over [0, this] m (0 = off)
  /// [learning] stop_threshold > 0: obms learns a stop output (stop_output =
  /// true) and commands zero while it exceeds this; 0 = off (two outputs)
  double stop_output_threshold = 0.0;
  std::size_t stop_neighbours = 0;     ///< [learning] stop_neighbours (0 = the network's stop output)
  bool consolidate = true;            ///< refit the output layer after the demonstrations and each correction round (when the preset keeps samples)
  double perturb_turn = 0.0;          ///< [teaching] perturb_turn: DART perturbation while teaching (0 = off)
  double perturb_tau_s = 0.3;         ///< [s] [teaching] perturb_tau_s
  std::string obms_binary;            ///< path of obms (default: next to the experiment binary)
  std::string work_dir;               ///< model dir and obms log; "" = a temporary directory, removed after
  std::string db_path;                ///< obms --db (SQLite recording); "" = none
  std::vector<std::string> test_worlds;  ///< after training, N trials in each of these worlds too (the trained model, reloaded)
  /// after the K demonstrations in the world, K more in each of these
  /// worlds, one network carried from world to world (teaching in several
  /// rooms); the trials and corrections then run in the world again
  std::vector<std::string> teach_worlds;
  bool record_paths = true;           ///< keep each run's trajectory in the report
  /// "project" (the virtual operator as it always drove) or "human" (a
  /// person-like one: human_style(), stops in the goal; issue 28)
  std::string operator_kind = "project";
  /// How a demonstration ends: "finish" (the project operator's: within
  /// demo_finish_m of the route's end, inside the goal), "stop" (where the
  /// operator has stopped the robot, after holding it still for
  /// stop_hold_s: the end of the task is taught) or "enter" (as soon as the
  /// robot enters the goal circle: nothing about stopping is taught; the
  /// ablation of "stop")
  std::string demo_end = "finish";
  double stop_hold_s = 1.0;           ///< [s] demo_end "stop": the robot held still this long before the demonstration ends
  OperatorOptions operator_options;   ///< the virtual operator
  StrayOptions stray_options;         ///< when it intervenes
  JudgeOptions judge_options;         ///< time_limit_s there is overridden per run
};

/// Checks the config; errors ("bad_argument") name the flag and value.
[[nodiscard]] common::Result<void> validate(const ExperimentConfig& config);

/// One run: a demonstration, a correction run or an evaluation trial.
struct RunRecord {
  std::string kind;                   ///< "demo", "correction", "trial" or "test" (a trial in a test world)
  std::string world;                  ///< the world's name (differs from the report's for "test" runs)
  int round = 0;                      ///< 0 = after the demonstrations; r = after correction round r
  int index = 0;                      ///< index within its kind and round
  int test = -1;                      ///< "test" runs: index into Report::tests
  sim::Pose start;                    ///< start pose (heading in radians)
  Verdict verdict;                    ///< how it ended
  int takeovers = 0;                  ///< correction runs: how often the operator took over
  double intervention_s = 0.0;        ///< [s] correction runs: time the operator drove
  std::uint32_t units_after = 0;      ///< network size at the end of the run
  std::uint64_t samples_after = 0;    ///< observations the network had learned at the end of the run
  std::vector<std::array<double, 2>> path;  ///< [m] the robot centre, every tick
};

/// One episode (PROTOCOL.md section 7.2) as the runner asked obms for it and
/// judged it: the runner's own record, which `obms-store report` on the
/// database of the run must reproduce (store::count_episodes is the one
/// definition of the counts both use). A demonstration run is a
/// `demonstration`; an evaluation trial a `trial`; a correction run a
/// `trial` that the operator's first intervention turns into a `correction`
/// (the trial then failed, reason `takeover`).
struct EpisodeEntry {
  std::optional<std::uint64_t> session;  ///< the recording session (telemetry `session`); none without --db
  std::uint64_t id = 0;                  ///< obms's episode id
  std::string kind;                      ///< demonstration, trial or correction
  std::optional<std::uint64_t> parent;   ///< correction: the trial it took over
  std::uint64_t start_tick = 0;          ///< its first tick
  std::uint64_t end_tick = 0;            ///< its last tick
  std::uint32_t units_start = 0;
  std::uint32_t units_end = 0;
  std::string outcome;                   ///< success or failure (the judge's verdict; failure after a takeover)
  std::string reason;                    ///< the judge's reason (goal, collision, timeout, ...) or takeover
};

/// One evaluation: N trials after round r.
struct RoundResult {
  int round = 0;
  std::uint32_t units = 0;            ///< network size during these trials
  std::uint64_t samples = 0;          ///< observations learned so far
  double success_rate = 0.0;          ///< successes / trials
  double mean_progress = 0.0;         ///< mean of the trials' progress
  int collisions = 0;                 ///< trials that ended in a collision
  double mean_stop_distance_m = 0.0;  ///< [m] successful trials: mean distance of the robot's rest from the goal's centre
};

/// The trained model's trials in another world (generalisation).
struct TestResult {
  std::string world;                  ///< its name
  std::string world_file;             ///< as given
  RoundResult result;                 ///< its N trials
};

/// The whole experiment.
struct Report {
  std::string world;                  ///< the world's name
  std::string world_file;             ///< as given
  int demos = 0;
  std::string inputs;
  std::string compass_encoding;
  std::string compass_reference;
  std::string preset;                 ///< learner preset ("" = none given)
  std::vector<std::string> ran_set;   ///< learner overrides ("" = the paper's preset)
  double perturb_turn = 0.0;          ///< teaching perturbation sigma (fraction of max wheel speed; 0 = off)
  double demo_finish_m = 0.25;        ///< [m] demonstrations ended this far before the route's end
  double finish_slowdown_m = 0.0;     ///< [m] the operator slowed down over this distance before the end (0 = not)
  double perturb_tau_s = 0.3;         ///< [s] its time constant
  std::string operator_kind = "project";  ///< ExperimentConfig::operator_kind
  std::string demo_end = "finish";        ///< ExperimentConfig::demo_end
  bool require_stop = false;              ///< trials succeed only when the robot stops in the goal
  double rate_hz = 20.0;              ///< control (and learning) rate [Hz]
  std::uint64_t seed = 0;
  double noise = 1.0;
  double demo_noise = 1.0;
  std::uint32_t units_after_demos = 0;    ///< network size after the demonstrations (the paper's figure)
  std::uint64_t samples_after_demos = 0;
  std::uint64_t samples_used_after_demos = 0;  ///< of those, the ones the network trained on (sample selection)
  int consolidations = 0;                 ///< model_consolidate refits applied
  bool mirror = false;
  bool realistic = false;
  std::vector<std::string> sim_set;
  double sonar_horizon_m = 0.0;
  double progress_m = 0.0;
  double stop_output_threshold = 0.0;    ///< 0 = no stop output
  std::string learn_target = "limited";  ///< what obms learned from the operator
  std::string learn_kernel = "auto";     ///< the RBF kernel obms was asked for
  std::string model_path;                 ///< where obms saved the model ("" when the work dir was temporary)
  std::vector<RoundResult> rounds;        ///< rounds[0] after the demonstrations, then one per correction round
  std::vector<RunRecord> runs;            ///< every run in order
  std::vector<TestResult> tests;          ///< one per test world
  std::vector<std::string> teach_worlds;  ///< names of the further worlds taught in, in order
  std::vector<std::array<double, 2>> growth;  ///< (observations, units) after every learned tick
  std::vector<EpisodeEntry> episodes;     ///< every episode ended, in order (JSON "episodes": per session)
  double wall_s = 0.0;                    ///< [s] wall-clock time of the whole experiment
  double sim_s = 0.0;                     ///< [s] simulated time of the whole experiment
  std::uint64_t ticks = 0;                ///< control ticks stepped
};

/// The obms.toml the runner writes for one start of obms (listening on an
/// ephemeral port, lock-step clock): `model_dir` and `load_model` go to
/// [model], `world_file` (absolute) to [hal]. [learning.ran] has preset
/// first, then the ran_set values (which override it); [teaching] has
/// perturb_turn, perturb_tau_s and perturb_seed (= the seed).
[[nodiscard]] std::string obms_config_text(const ExperimentConfig& config, const std::string& model_dir,
                                           const std::string& load_model, const std::string& world_file);

/// Runs the experiment. Errors name what failed (daemon start, a protocol
/// request and its error code, ...); the daemon is stopped either way.
[[nodiscard]] common::Result<Report> run_experiment(const ExperimentConfig& config);

/// The report as JSON: {"world", "demos", "inputs", "units", "success_rate",
/// "trials": [{"start": [x, y, heading_deg], "success", "collision",
/// "time_s", "progress", "reason"}], "rounds": [...], "runs": [...], ...}.
/// "units" and "success_rate" are the final round's; "trials" are its trials.
/// "episodes" has, per recording session, the counts of `obms-store report`
/// computed from the runner's own EpisodeEntry list (store::count_episodes).
[[nodiscard]] nlohmann::json to_json(const Report& report);
/// One line: world, inputs, demos, units, success per round, timing.
[[nodiscard]] std::string summary_line(const Report& report);

/// Trial starts: for trial i, the world start i mod |starts| moved by a
/// seeded uniform offset (+-jitter_m in x and y, +-jitter_deg in heading),
/// resampled while the body would overlap an obstacle or the pose equals a
/// demonstration start. Deterministic for a seed.
[[nodiscard]] std::vector<sim::Pose> perturbed_starts(const sim::World& world, int count, double jitter_m,
                                                      double jitter_deg, std::uint64_t seed,
                                                      const std::vector<sim::Pose>& avoid);

}  // namespace experiment
