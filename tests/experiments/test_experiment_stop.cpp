// The end of the task taught (issue 28), end to end: the real obms binary
// on the lock-step simulator, the person-like operator teaching the paper's
// obstacle room with 4 demonstrations that end with the robot held still
// in the goal, trials judged on stopping inside the goal (experiment
// --operator human, as the command line sets it). With the stop output
// ([learning] stop_output, the neighbours' vote) trials stop in the goal;
// without it (main before issue 28's stop output) none does: the wheel
// outputs blend the stop into a slower drive. Deterministic (fixed seed).

#include <gtest/gtest.h>

#include <string>

#include "tools/experiment/experiment.hpp"
#include "tools/experiment/virtual_operator.hpp"

namespace experiment {
namespace {

ExperimentConfig person_teaches_obstacle() {
  ExperimentConfig c;
  c.world_path = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/obstacle.json";
  c.obms_binary = std::string(OBMS_BINARY_DIR) + "/bin/obms";
  c.demos = 4;
  c.trials = 6;
  c.seed = 1;
  // What `experiment` sets for the teach preset and --operator human.
  c.perturb_turn = 0.45;
  c.perturb_tau_s = 0.45;
  c.demo_finish_m = 0.05;
  c.operator_kind = "human";
  c.operator_options = human_style(c.operator_options);
  c.demo_end = "stop";
  c.judge_options.require_stop = true;
  return c;
}

int stops_in_goal(const Report& r, double radius_m) {
  int n = 0;
  for (const auto& run : r.runs) {
    if (run.kind != "trial" || !run.verdict.success) continue;
    EXPECT_EQ(run.verdict.reason, "goal");
    EXPECT_LE(run.verdict.goal_distance_m, radius_m);  // stopped inside the circle
    ++n;
  }
  return n;
}

TEST(ExperimentStop, TheStopOutputStopsTheRobotInsideTheGoal) {
  ExperimentConfig c = person_teaches_obstacle();
  c.stop_output_threshold = 0.5;
  c.stop_neighbours = 10;
  auto r = run_experiment(c);
  ASSERT_TRUE(r) << r.error().code << ": " << r.error().message;
  const nlohmann::json j = to_json(*r);
  EXPECT_EQ(j["stop_output_threshold"], 0.5);
  // The goal of etc/worlds/obstacle.json has radius 0.4 m.
  EXPECT_GE(stops_in_goal(*r, 0.4), 3) << j["success_rate"];
}

TEST(ExperimentStop, WithoutTheStopOutputNoTrialStopsInTheGoal) {
  auto r = run_experiment(person_teaches_obstacle());
  ASSERT_TRUE(r) << r.error().code << ": " << r.error().message;
  EXPECT_EQ(stops_in_goal(*r, 0.4), 0);
}

}  // namespace
}  // namespace experiment
