// experiment: the paper's teach-by-driving experiment (section 4) end to end
// against the real obms (see tools/experiment/experiment.hpp). Prints one
// summary line; --report writes the JSON report. Exceptions stop here.

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "common/version.hpp"
#include "tools/experiment/experiment.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"experiment: teach obms by K demonstrations on the simulator, then judge N autonomous trials"};
  app.set_version_flag("--version", common::version_line("experiment"));
  experiment::ExperimentConfig config;
  std::string report_path;
  app.add_option("--world", config.world_path, "world file (etc/worlds/*.json)")->required();
  app.add_option("--demos", config.demos, "K demonstrations in teleop with learning, from the world's starts");
  app.add_option("--trials", config.trials, "N autonomous trials from perturbed, held-out starts");
  app.add_option("--inputs", config.inputs, "network inputs: sonar or sonar+compass");
  app.add_option("--compass", config.compass_encoding, "compass encoding with sonar+compass: raw (paper) or sincos");
  app.add_option("--compass-reference", config.compass_reference,
                 "with sonar+compass, the heading is measured from: world (paper: the world's +x) or start (the "
                 "heading where each demonstration or trial began, so turned rooms read the same)");
  app.add_option("--seed", config.seed, "seed of the simulator, the operator and the start perturbations");
  app.add_option("--interventions", config.interventions,
                 "R rounds of corrections (operator takes over when the robot strays) and re-evaluation");
  app.add_option("--noise", config.noise, "sensor noise scale in the trials (1 = simulator default, 0 = exact)");
  app.add_option("--demo-noise", config.demo_noise, "sensor noise scale while teaching");
  app.add_flag("--realistic", config.realistic,
               "realistic sensors in the simulator ([hal.sim] realistic: sonar echoes by the angle of incidence, "
               "cross-talk, wheel slip; sim/README.md)");
  app.add_option("--demo-seconds", config.demo_seconds, "cut each demonstration after this long (0 = whole route)");
  app.add_option("--jitter-m", config.start_jitter_m, "trial start position perturbation +- [m]");
  app.add_option("--jitter-deg", config.start_jitter_deg, "trial start heading perturbation +- [deg]");
  app.add_option("--time-limit", config.time_limit_s, "per-run time limit [s] (0 = 2 x route time + 10 s)");
  app.add_option("--speed", config.operator_options.cruise_m_s, "the operator's cruise speed [m/s]");
  app.add_option("--stick-noise", config.operator_options.stick_noise, "sigma of the operator's hand noise [stick units]");
  app.add_option("--stick-noise-tau", config.operator_options.stick_noise_tau_s, "time constant of that noise [s]");
  app.add_option("--reaction-delay", config.operator_options.reaction_delay_s, "the operator's reaction delay [s]");
  app.add_option("--lookahead", config.operator_options.lookahead_m, "the operator's pure-pursuit lookahead [m]");
  app.add_option("--rate", config.rate_hz, "control rate [Hz]");
  app.add_option("--finish-slowdown", config.operator_options.finish_slowdown_m,
                 "the operator slows down linearly over this distance before the route's end, to 30 % of its "
                 "speed at the goal, as a person stopping there [m] (0 = drives through the goal at cruise speed)");
  std::string ran_set;
  std::string sim_set;
  app.add_option("--sim-set", sim_set,
                 "simulator overrides echo.NAME=VALUE or traction.NAME=VALUE[,...] ([hal.sim.echo], [hal.sim.traction]; "
                 "over --realistic), e.g. echo.crosstalk_probability=0");
  std::string test_worlds;
  std::string teach_worlds;
  app.add_option("--teach-world", teach_worlds,
                 "after the demonstrations in --world, --demos more in each of these worlds, one network carried "
                 "from world to world; trials and corrections then run in --world (FILE[,FILE...]; teaching in "
                 "several rooms)");
  app.add_option("--test-world", test_worlds,
                 "after training, N trials in each of these worlds too (FILE[,FILE...]; generalisation)");
  app.add_option("--set", ran_set,
                 "learner overrides NAME=VALUE[,NAME=VALUE...] over the preset ([learning.ran])");
  app.add_option("--preset", config.preset,
                 "learner preset: paper, platt or teach (default teach, the project's recommendation); --set values override it");
  auto* perturb_opt = app.add_option("--perturb-turn", config.perturb_turn,
                 "DART: sigma of the turn perturbation added while teaching, a fraction of the max wheel speed "
                 "(0 = off; default 0.45 with the teach preset, the recommended teaching protocol, 0 otherwise, "
                 "so --preset paper teaches as the paper did)");
  auto* tau_opt = app.add_option("--perturb-tau", config.perturb_tau_s,
                                 "DART: time constant of that perturbation [s] (default 0.45 with the teach preset, else 0.3)");
  auto* finish_opt = app.add_option(
      "--demo-finish", config.demo_finish_m,
      "a demonstration ends this far before the route's end [m], inside the goal (default 0.05 with the teach "
      "preset: the operator drives into the goal, so the approach to it is taught; otherwise 0.25, where a trial "
      "counts as arrived, as the paper's runs ended)");
  app.add_option("--operator", config.operator_kind,
                 "who teaches: project (the virtual operator, default) or human (a person-like one: reacts to what it "
                 "saw 0.2-0.3 s ago, stick lag 0.15 s, stick steps of 0.05, speed 0.24-0.40 m/s and steering gain "
                 "+-20 % drawn per demonstration, stops when the robot enters the goal; it then also sets "
                 "--demo-end stop and --arrive stop). The single options below override it");
  auto* demo_end_opt = app.add_option(
      "--demo-end", config.demo_end,
      "how a demonstration ends: finish (within --demo-finish of the route's end, the project operator's), stop "
      "(where the operator stopped the robot, after --stop-hold s still: the arrival is taught; default with "
      "--operator human) or enter (as soon as the robot enters the goal circle: the ablation)");
  app.add_option("--stop-hold", config.stop_hold_s,
                 "--demo-end stop: the robot is held still this long at the end of a demonstration, neutral stick "
                 "taught [s] (default 1)");
  std::string arrive;
  app.add_option("--arrive", arrive,
                 "when a trial on an open route succeeds: enter (the robot enters the goal, the paper's judge; default "
                 "with --operator project) or stop (it stops inside the goal, still for 1 s; default with --operator "
                 "human); the report gives the stop's distance from the goal centre");
  auto* delay_max_opt = app.add_option("--reaction-delay-max", config.operator_options.reaction_delay_max_s,
                                       "the run's reaction delay is uniform in [--reaction-delay, this] [s] (0 = fixed)");
  auto* speed_max_opt = app.add_option("--speed-max", config.operator_options.cruise_max_m_s,
                                       "the run's cruise speed is uniform in [--speed, this] [m/s] (0 = fixed)");
  auto* gain_opt = app.add_option("--steer-gain-variation", config.operator_options.steer_gain_variation,
                                  "the run's steering gain is uniform in 1 +- this");
  auto* lag_opt = app.add_option("--stick-lag", config.operator_options.stick_lag_s,
                                 "first-order lag of the stick behind the operator's hand [s] (0 = none)");
  auto* quantum_opt = app.add_option("--stick-quantum", config.operator_options.stick_quantum,
                                     "the stick reports multiples of this (0 = continuous)");
  auto* speed_opt_ptr = app.get_option("--speed");
  auto* delay_opt_ptr = app.get_option("--reaction-delay");
  app.add_option("--report", report_path, "write the JSON report here");
  app.add_option("--db", config.db_path, "obms --db: record every tick in this SQLite file");
  app.add_option("--obms", config.obms_binary, "the obms binary (default: next to this one)");
  app.add_option("--work-dir", config.work_dir, "keep obms's config, log and models here (default: temporary)");
  bool no_paths = false;
  app.add_flag("--no-paths", no_paths, "leave trajectories out of the report");
  auto* horizon_opt = app.add_option(
      "--sonar-horizon", config.sonar_horizon_m,
      "[learning] sonar_horizon_m: sonar inputs scaled up to this range, farther reads as far [m] (0 = the sonars' "
      "max range, the paper's scaling)");
  app.add_option("--progress", config.progress_m,
                 "[learning] progress_m: the distance driven since the run began as one more input, scaled over [0, "
                 "this] m (0 = off; tells apart places that look alike along a route)");
  app.add_option("--stop-output", config.stop_output_threshold,
                 "[learning] stop_output with this stop_threshold: a third network output learns where the operator "
                 "holds the robot still, and the wheels are commanded 0 while it exceeds the threshold, in (0, 1) "
                 "(0 = off, the default; learn/README.md, \"The stop output\")");
  app.add_option("--stop-neighbours", config.stop_neighbours,
                 "[learning] stop_neighbours: with --stop-output, stop when the held-still fraction of the k kept "
                 "samples nearest to the input exceeds the threshold (0 = the network's stop output decides)");
  auto* target_opt = app.add_option(
      "--learn-target", config.learn_target,
      "[learning] target: what the network learns from the operator, limited (the command after the speed clip and "
      "slew limit, the wheels' command; default) or command (as sent, before issue 28; default with --preset paper, "
      "so the paper's figures are reproduced as they were)");
  auto* kernel_opt = app.add_option(
      "--learn-kernel", config.learn_kernel,
      "[learning] kernel: the network's RBF kernel in obms, auto (vectorised where the CPU has AVX2/FMA; default), "
      "scalar (the specification's arithmetic bit for bit; default with --preset paper, whose figures were taken "
      "with it) or vectorised");
  app.add_flag("--mirror", config.mirror, "also learn every demonstration mirrored left-right ([learning] mirror)");
  app.add_flag("--consolidate,!--no-consolidate", config.consolidate,
               "refit the output layer after the demonstrations and each correction round (default on; "
               "a preset that keeps no samples, like paper, has nothing to refit)");
  CLI11_PARSE(app, argc, argv);
  // The recommended teaching protocol goes with the teach preset
  // (docs/results/generalisation.md measures it); any other preset teaches
  // without a perturbation unless asked.
  if (perturb_opt->count() == 0) config.perturb_turn = config.preset == "teach" ? 0.45 : 0.0;
  if (tau_opt->count() == 0 && config.preset == "teach") config.perturb_tau_s = 0.45;
  (void)horizon_opt;
  if (finish_opt->count() == 0) config.demo_finish_m = config.preset == "teach" ? 0.05 : -1.0;
  config.record_paths = !no_paths;
  if (target_opt->count() == 0 && config.preset == "paper") config.learn_target = "command";
  // The vectorised kernel's last-bit differences change the paper corridor's
  // correction round (1203 units and 10/10 with scalar, 1125 and 4/10
  // vectorised): the paper preset keeps the arithmetic its figures had.
  if (kernel_opt->count() == 0 && config.preset == "paper") config.learn_kernel = "scalar";
  if (config.operator_kind == "human") {
    // The person's style, then any single option given on the command line.
    const experiment::OperatorOptions given = config.operator_options;
    config.operator_options = experiment::human_style(given);
    auto& o = config.operator_options;
    if (speed_opt_ptr->count() > 0) o.cruise_m_s = given.cruise_m_s;
    if (delay_opt_ptr->count() > 0) o.reaction_delay_s = given.reaction_delay_s;
    if (delay_max_opt->count() > 0) o.reaction_delay_max_s = given.reaction_delay_max_s;
    if (speed_max_opt->count() > 0) o.cruise_max_m_s = given.cruise_max_m_s;
    if (gain_opt->count() > 0) o.steer_gain_variation = given.steer_gain_variation;
    if (lag_opt->count() > 0) o.stick_lag_s = given.stick_lag_s;
    if (quantum_opt->count() > 0) o.stick_quantum = given.stick_quantum;
    if (demo_end_opt->count() == 0) config.demo_end = "stop";
    if (arrive.empty()) arrive = "stop";
  }
  if (!arrive.empty() && arrive != "enter" && arrive != "stop") {
    std::fprintf(stderr, "experiment: bad_argument: --arrive '%s': must be enter or stop\n", arrive.c_str());
    return 2;
  }
  config.judge_options.require_stop = arrive == "stop";
  const auto split = [](const std::string& text, std::vector<std::string>& out) {
    for (std::size_t pos = 0; pos < text.size();) {
      const std::size_t comma = std::min(text.find(',', pos), text.size());
      out.push_back(text.substr(pos, comma - pos));
      pos = comma + 1;
    }
  };
  split(ran_set, config.ran_set);
  split(sim_set, config.sim_set);
  split(test_worlds, config.test_worlds);
  split(teach_worlds, config.teach_worlds);

  auto report = experiment::run_experiment(config);
  if (!report) {
    std::fprintf(stderr, "experiment: %s: %s\n", report.error().code.c_str(), report.error().message.c_str());
    return report.error().code == "bad_argument" || report.error().code == "bad_world" ? 2 : 1;
  }
  std::cout << experiment::summary_line(*report) << std::endl;
  if (!report_path.empty()) {
    std::ofstream out(report_path + ".tmp");
    out << experiment::to_json(*report).dump() << "\n";
    out.close();
    if (!out || std::rename((report_path + ".tmp").c_str(), report_path.c_str()) != 0) {
      std::fprintf(stderr, "experiment: io: cannot write report %s\n", report_path.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "experiment: fatal: %s\n", e.what());
    return 1;
  }
}
