// The experiment end to end: the real obms binary (build/bin/obms, started
// as a child process) on the simulated corridor with the lock-step clock,
// the virtual operator driving it over TCP. Small on purpose (2 demos, 2
// trials): it checks the report's schema, that the same seed gives the same
// network and outcomes, and that teaching helps; particular numbers only for
// the paper preset's published corridor row, which must stay exact.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "store/episode_report.hpp"
#include "store/reader.hpp"
#include "tools/experiment/experiment.hpp"

namespace experiment {
namespace {

ExperimentConfig small_corridor() {
  ExperimentConfig c;
  c.world_path = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";
  c.obms_binary = std::string(OBMS_BINARY_DIR) + "/bin/obms";
  c.demos = 2;
  c.trials = 2;
  c.seed = 5;
  c.time_limit_s = 40.0;
  return c;
}

TEST(ExperimentEndToEnd, ReportHasTheDocumentedSchema) {
  ExperimentConfig c = small_corridor();
  auto r = run_experiment(c);
  ASSERT_TRUE(r) << r.error().code << ": " << r.error().message;
  const nlohmann::json j = to_json(*r);
  for (const char* key : {"world", "demos", "inputs", "units", "success_rate", "trials", "rounds", "runs", "growth"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["world"], "corridor");
  EXPECT_EQ(j["demos"], 2);
  EXPECT_EQ(j["inputs"], "sonar");
  EXPECT_GT(j["units"].get<int>(), 0);  // the demonstrations taught something
  ASSERT_EQ(j["trials"].size(), 2u);
  for (const auto& t : j["trials"]) {
    ASSERT_EQ(t["start"].size(), 3u);
    EXPECT_TRUE(t["success"].is_boolean());
    EXPECT_TRUE(t["collision"].is_boolean());
    EXPECT_GE(t["time_s"].get<double>(), 0.0);
    EXPECT_GE(t["progress"].get<double>(), 0.0);
    EXPECT_LE(t["progress"].get<double>(), 1.0);
  }
  const double rate = j["success_rate"].get<double>();
  EXPECT_GE(rate, 0.0);
  EXPECT_LE(rate, 1.0);
  // Demonstrations by the virtual operator reach the goal without collision.
  int demos = 0;
  for (const auto& run : r->runs) {
    if (run.kind != "demo") continue;
    ++demos;
    EXPECT_TRUE(run.verdict.success) << "demo " << run.index << ": " << run.verdict.reason;
    EXPECT_FALSE(run.path.empty());
  }
  EXPECT_EQ(demos, 2);
  // Trial starts are not the demonstrations' starts.
  for (const auto& run : r->runs) {
    if (run.kind != "trial") continue;
    for (int k = 0; k < 2; ++k) {
      const auto& s = r->runs[static_cast<std::size_t>(k)].start;
      EXPECT_FALSE(run.start.x_m == s.x_m && run.start.y_m == s.y_m && run.start.heading_rad == s.heading_rad);
    }
  }
  // The growth curve never shrinks (no pruning in the paper's preset).
  for (std::size_t i = 1; i < r->growth.size(); ++i) EXPECT_GE(r->growth[i][1], r->growth[i - 1][1]);
  EXPECT_EQ(static_cast<std::uint32_t>(r->growth.back()[1]), r->units_after_demos);
}

// Issue 29: the experiment records its runs as episodes through the same
// requests as `rcss teach`, so the database's report (obms-store report)
// gives exactly the experiment's own counts: its demonstrations, its trials
// (each correction run is a trial, taken over at the operator's first
// intervention), their outcomes as its judge saw them, and the rounds.
TEST(ExperimentEndToEnd, TheStoresEpisodeReportGivesTheExperimentsOwnCounts) {
  ExperimentConfig c = small_corridor();
  c.trials = 3;
  c.interventions = 1;
  c.preset = "paper";
  const std::string db = testing::TempDir() + "experiment-episodes-" + std::to_string(::getpid()) + ".sqlite";
  std::filesystem::remove(db);
  c.db_path = db;
  auto r = run_experiment(c);
  ASSERT_TRUE(r) << r.error().code << ": " << r.error().message;

  // The experiment's own counts, from its runs and its judge.
  std::uint32_t demos = 0, trials = 0, successes = 0, takeovers = 0;
  std::vector<std::string> outcomes;  // each trial's, in order, as the runner judged it
  for (const auto& run : r->runs) {
    if (run.kind == "demo") {
      ++demos;
    } else if (run.kind == "trial" || run.kind == "correction") {
      ASSERT_NE(run.verdict.reason, "no_model");
      ++trials;
      const bool taken_over = run.kind == "correction" && run.takeovers > 0;
      takeovers += taken_over ? 1 : 0;
      const bool success = !taken_over && run.verdict.success;
      successes += success ? 1 : 0;
      outcomes.push_back(success ? "success" : "failure");
    }
  }
  ASSERT_EQ(demos, 2u);
  ASSERT_EQ(trials, 9u);  // 3 trials, 3 correction runs, 3 trials again
  ASSERT_GT(takeovers, 0u) << "the corrections round never intervened: nothing of the takeover was tested";

  auto reader = store::Reader::open(db);
  ASSERT_TRUE(reader) << reader.error().message;
  auto sessions = reader->sessions();
  ASSERT_TRUE(sessions);
  std::vector<store::SessionId> ids;
  for (const auto& s : *sessions) ids.push_back(s.id);
  auto stored = store::session_report(*reader, ids);
  ASSERT_TRUE(stored) << stored.error().message;
  EXPECT_EQ(stored->demos, demos);
  EXPECT_EQ(stored->discarded, 0u);
  EXPECT_EQ(stored->units_after_demos, r->units_after_demos);
  EXPECT_EQ(stored->trials, trials);
  EXPECT_EQ(stored->successes, successes);
  EXPECT_EQ(stored->takeovers, takeovers);
  EXPECT_EQ(stored->corrections, takeovers);  // every takeover's correction is kept
  EXPECT_EQ(stored->units, r->rounds.back().units);
  std::vector<std::string> stored_outcomes;
  for (const auto& e : stored->episodes) {
    if (e.row.kind == "trial") stored_outcomes.push_back(e.row.outcome);
    EXPECT_TRUE(e.row.end_tick.has_value()) << "episode " << e.row.id << " left open";
  }
  EXPECT_EQ(stored_outcomes, outcomes);
  // The last round is the experiment's last evaluation: its trials, its rate.
  ASSERT_FALSE(stored->rounds.empty());
  EXPECT_EQ(stored->rounds.back().trials, 3u);
  EXPECT_DOUBLE_EQ(stored->rounds.back().success_rate, r->rounds.back().success_rate);
  // And the experiment's JSON carries the same figures, interval included.
  const nlohmann::json mine = to_json(*r)["episodes"];
  const nlohmann::json theirs = nlohmann::json::parse(store::report_summary_json(*stored));
  EXPECT_EQ(mine, theirs);
  std::filesystem::remove(db);
}

TEST(ExperimentEndToEnd, SameSeedSameNetworkAndOutcomes) {
  ExperimentConfig c = small_corridor();
  auto a = run_experiment(c);
  auto b = run_experiment(c);
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(a->units_after_demos, b->units_after_demos);
  EXPECT_EQ(a->ticks, b->ticks);
  ASSERT_EQ(a->runs.size(), b->runs.size());
  for (std::size_t i = 0; i < a->runs.size(); ++i) {
    EXPECT_EQ(a->runs[i].verdict.success, b->runs[i].verdict.success) << i;
    EXPECT_EQ(a->runs[i].verdict.reason, b->runs[i].verdict.reason) << i;
    EXPECT_DOUBLE_EQ(a->runs[i].verdict.progress, b->runs[i].verdict.progress) << i;
    EXPECT_DOUBLE_EQ(a->runs[i].verdict.time_s, b->runs[i].verdict.time_s) << i;
    ASSERT_EQ(a->runs[i].path.size(), b->runs[i].path.size()) << i;
    EXPECT_EQ(a->runs[i].path.back(), b->runs[i].path.back()) << i;
  }
}

TEST(ExperimentEndToEnd, TaughtRobotGetsFurtherThanAnUntaughtOne) {
  ExperimentConfig taught = small_corridor();
  ExperimentConfig untaught = small_corridor();
  untaught.demos = 0;  // an empty network: obms refuses autonomous, the robot stays put
  auto t = run_experiment(taught);
  auto u = run_experiment(untaught);
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_TRUE(u) << u.error().message;
  ASSERT_FALSE(t->rounds.empty());
  ASSERT_FALSE(u->rounds.empty());
  EXPECT_EQ(u->units_after_demos, 0u);
  for (const auto& run : u->runs) EXPECT_EQ(run.verdict.reason, "no_model");
  EXPECT_GT(t->rounds[0].mean_progress, u->rounds[0].mean_progress);
}

TEST(ExperimentEndToEnd, PerturbedTeachingIsReportedDeterministicAndChangesWhatIsTaught) {
  ExperimentConfig plain = small_corridor();
  plain.trials = 1;
  ExperimentConfig perturbed = plain;
  perturbed.perturb_turn = 0.3;
  perturbed.perturb_tau_s = 0.3;
  auto p = run_experiment(plain);
  auto a = run_experiment(perturbed);
  auto b = run_experiment(perturbed);
  ASSERT_TRUE(p) << p.error().message;
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b) << b.error().message;
  const nlohmann::json j = to_json(*a);
  EXPECT_EQ(j["teaching"]["perturb_turn"], 0.3);
  EXPECT_EQ(j["teaching"]["perturb_tau_s"], 0.3);
  EXPECT_NE(summary_line(*a).find("perturb=0.30"), std::string::npos) << summary_line(*a);
  EXPECT_EQ(to_json(*p)["teaching"]["perturb_turn"], 0.0);
  // Same seed, same perturbations: the same network and runs.
  EXPECT_EQ(a->units_after_demos, b->units_after_demos);
  EXPECT_EQ(a->ticks, b->ticks);
  ASSERT_EQ(a->runs.size(), b->runs.size());
  for (std::size_t i = 0; i < a->runs.size(); ++i) EXPECT_EQ(a->runs[i].path, b->runs[i].path) << i;
  // The demonstrations were driven differently from the unperturbed ones
  // (and the operator still brought the robot to the goal).
  ASSERT_EQ(a->runs.size(), p->runs.size());
  for (std::size_t i = 0; i < a->runs.size(); ++i) {
    if (a->runs[i].kind != "demo") continue;
    EXPECT_TRUE(a->runs[i].verdict.success) << "demo " << i << ": " << a->runs[i].verdict.reason;
    EXPECT_NE(a->runs[i].path, p->runs[i].path) << i;
  }
}

// The paper preset stays exact: docs/results/paper-experiments.md's corridor
// row (3 demonstrations, 10 trials, one round of corrections, seed 1), run
// through the experiment binary's own command line so that what --preset
// paper implies (the command as the learning target, the scalar kernel) is
// what is tested. With the vectorised kernel the correction round ends with
// 1125 units and 4/10: its last-bit differences change which units a long
// run allocates.
TEST(ExperimentEndToEnd, PaperPresetCorridorCorrectionRoundIsThePublishedOne) {
  const std::string report = (std::filesystem::temp_directory_path() /
                              ("paper-corridor-" + std::to_string(::getpid()) + ".json"))
                                 .string();
  const std::string command = std::string(OBMS_BINARY_DIR) + "/bin/experiment --world " + OBMS_SOURCE_DIR +
                              "/etc/worlds/corridor.json --demos 3 --trials 10 --interventions 1 --seed 1 "
                              "--preset paper --obms " + OBMS_BINARY_DIR + "/bin/obms --report " + report +
                              " > /dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::ifstream in(report);
  ASSERT_TRUE(in) << report;
  const nlohmann::json j = nlohmann::json::parse(in);
  std::filesystem::remove(report);
  EXPECT_EQ(j["learn_kernel"], "scalar");
  ASSERT_EQ(j["rounds"].size(), 2u);
  EXPECT_EQ(j["rounds"][0]["units"], 371);
  EXPECT_EQ(j["rounds"][0]["success_rate"], 0.0);
  EXPECT_EQ(j["rounds"][1]["units"], 1203);
  EXPECT_EQ(j["rounds"][1]["success_rate"], 1.0);
}

TEST(ExperimentEndToEnd, BadWorldFileIsAClearError) {
  ExperimentConfig c = small_corridor();
  c.world_path = "/nonexistent/world.json";
  auto r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent/world.json"), std::string::npos) << r.error().message;
}

TEST(ExperimentEndToEnd, MissingDaemonBinaryIsAClearError) {
  ExperimentConfig c = small_corridor();
  c.obms_binary = "/nonexistent/obms";
  auto r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "spawn");
  EXPECT_NE(r.error().message.find("/nonexistent/obms"), std::string::npos);
}

TEST(ExperimentEndToEnd, BadArgumentsNameTheFlag) {
  ExperimentConfig c = small_corridor();
  c.inputs = "lidar";
  auto r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_argument");
  EXPECT_NE(r.error().message.find("--inputs"), std::string::npos);
  c = small_corridor();
  c.ran_set = {"eta"};
  r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--set"), std::string::npos);
}

// Teaching in several worlds: the demonstrations of --teach-world run in
// that world, the network taught in the first one is carried into it (the
// model file holds the units and the kept samples), and the trials run in
// the first world again.
TEST(ExperimentEndToEnd, TeachWorldsCarryOneNetworkAndTheTrialsRunInTheFirstWorld) {
  ExperimentConfig c = small_corridor();
  c.demos = 1;
  c.trials = 1;
  c.teach_worlds = {std::string(OBMS_SOURCE_DIR) + "/etc/worlds/perturbed/corridor-w1.4-t90.json"};
  auto r = run_experiment(c);
  ASSERT_TRUE(r) << r.error().code << ": " << r.error().message;
  std::vector<const RunRecord*> demos;
  for (const auto& run : r->runs) {
    if (run.kind == "demo") demos.push_back(&run);
    if (run.kind == "trial") {
      EXPECT_EQ(run.world, "corridor");
    }
  }
  ASSERT_EQ(demos.size(), 2u);
  EXPECT_EQ(demos[0]->world, "corridor");
  EXPECT_EQ(demos[1]->world, "corridor-w1.4-t90");
  EXPECT_TRUE(demos[1]->verdict.success) << demos[1]->verdict.reason;
  EXPECT_NE(demos[0]->index, demos[1]->index);  // each has its own seed
  // Carried, not restarted: the network after both drives has trained on
  // more samples than the second drive alone taught.
  const std::uint64_t second_only = r->samples_after_demos - demos[0]->samples_after;
  EXPECT_GT(r->samples_used_after_demos, second_only);
  EXPECT_GE(demos[1]->units_after, demos[0]->units_after);
  EXPECT_EQ(r->units_after_demos, demos[1]->units_after);
  const nlohmann::json j = to_json(*r);
  EXPECT_EQ(j["teach_worlds"], nlohmann::json::array({"corridor-w1.4-t90"}));
  EXPECT_NE(summary_line(*r).find("demos=1 (in 2 worlds)"), std::string::npos) << summary_line(*r);
}

// Read before anything runs: with no obms binary at all the error is still
// the world file's.
TEST(ExperimentEndToEnd, BadTeachOrTestWorldIsAClearErrorBeforeTeaching) {
  ExperimentConfig c = small_corridor();
  c.demos = 1;
  c.trials = 0;
  c.teach_worlds = {"/nonexistent/room.json"};
  c.obms_binary = "/nonexistent/obms";  // refused before obms would start
  auto r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent/room.json"), std::string::npos) << r.error().message;
  c.teach_worlds = {};
  c.test_worlds = {"/nonexistent/other.json"};
  r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("/nonexistent/other.json"), std::string::npos) << r.error().message;
  c = small_corridor();
  c.teach_worlds = {""};
  r = run_experiment(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_argument");
  EXPECT_NE(r.error().message.find("--teach-world"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace experiment
