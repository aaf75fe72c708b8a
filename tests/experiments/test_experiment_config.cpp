// The obms.toml the experiment runner generates (no daemon): the teaching
// perturbation flags and the learner preset land in the right tables.

#include <gtest/gtest.h>

#include <cmath>

#include <string>

#include "hal/config/robot_config.hpp"
#include "obms/config.hpp"
#include "tools/experiment/experiment.hpp"

namespace experiment {
namespace {

ExperimentConfig base() {
  ExperimentConfig c;
  c.world_path = "w.json";
  return c;
}

TEST(ExperimentConfigText, RealisticAndSimSetLandInHalSimAndObmsReadsThem) {
  // Off by default: no [hal.sim] at all, the committed figures' simulator.
  EXPECT_EQ(obms_config_text(base(), "/m", "", "/w.json").find("[hal.sim"), std::string::npos);
  ExperimentConfig c = base();
  c.realistic = true;
  c.sim_set = {"echo.crosstalk_probability=0", "traction.friction_coefficient=0.1", "echo.critical_angle_deg=40"};
  ASSERT_TRUE(validate(c));
  const std::string text = obms_config_text(c, "/m", "", "/w.json");
  auto parsed = obms::parse_config(text, "experiment.toml");
  ASSERT_TRUE(parsed) << parsed.error().message << "\n" << text;
  auto sim = hal::config::parse_sim(parsed->hal.sim, "experiment.toml", hal::RobotDescription{}, "hal.sim");
  ASSERT_TRUE(sim) << sim.error().message;
  EXPECT_TRUE(sim->options.echo.enabled);
  EXPECT_EQ(sim->options.echo.crosstalk_probability, 0.0);
  EXPECT_EQ(sim->options.echo.critical_angle_deg, 40.0);
  EXPECT_EQ(sim->options.traction.friction_coefficient, 0.1);
  c.sim_set = {"echo.crosstalk=0.1x"};
  auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--sim-set 'echo.crosstalk=0.1x'"), std::string::npos) << r.error().message;
  c.sim_set = {"noise.sonar_sigma_m=0"};
  EXPECT_FALSE(validate(c));
}

TEST(ExperimentConfigText, TeachingTableCarriesThePerturbationFlags) {
  ExperimentConfig c = base();
  c.seed = 12;
  c.perturb_turn = 0.3;
  c.perturb_tau_s = 0.45;
  ASSERT_TRUE(validate(c));
  const std::string text = obms_config_text(c, "/m", "", "/w.json");
  EXPECT_NE(text.find("[teaching]\nperturb_turn = 0.3\nperturb_tau_s = 0.45\nperturb_seed = 12\n"), std::string::npos)
      << text;
  // Off by default: the table says so explicitly.
  const std::string off = obms_config_text(base(), "/m", "", "/w.json");
  EXPECT_NE(off.find("[teaching]\nperturb_turn = 0\nperturb_tau_s = 0.3\n"), std::string::npos) << off;
}

TEST(ExperimentConfigText, PresetComesFirstInLearningRanAndSetValuesOverrideIt) {
  ExperimentConfig c = base();
  c.preset = "fewshot";
  c.ran_set = {"eta=0.05", "criterion=error_norm"};
  ASSERT_TRUE(validate(c));
  const std::string text = obms_config_text(c, "/m", "", "/w.json");
  EXPECT_NE(text.find("[learning.ran]\npreset = \"fewshot\"\neta = 0.05\ncriterion = \"error_norm\"\n"),
            std::string::npos)
      << text;
  c.ran_set.clear();
  const std::string only = obms_config_text(c, "/m", "", "/w.json");
  EXPECT_NE(only.find("[learning.ran]\npreset = \"fewshot\"\n"), std::string::npos) << only;
  // The default config is the project's recommendation, the teach preset.
  EXPECT_EQ(ExperimentConfig{}.preset, "teach");
  c.preset.clear();
  // No preset, no --set: no [learning.ran] at all (obms's own default, the paper's).
  EXPECT_EQ(obms_config_text(c, "/m", "", "/w.json").find("[learning.ran]"), std::string::npos);
}

TEST(ExperimentConfigText, BadPerturbationAndPresetFlagsAreNamed) {
  ExperimentConfig c = base();
  c.perturb_turn = 0.6;
  auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--perturb-turn"), std::string::npos);
  c = base();
  c.perturb_tau_s = 0.0;
  r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--perturb-tau"), std::string::npos);
  c = base();
  c.preset = "paper\"\n[x]";
  r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--preset"), std::string::npos);
}

// --compass-reference reaches obms as [learning] compass_reference, and it
// is refused where it would change nothing.
TEST(ExperimentConfigText, TheCompassReferenceReachesObmsAndIsChecked) {
  ExperimentConfig c = base();
  c.inputs = "sonar+compass";
  c.compass_reference = "start";
  ASSERT_TRUE(validate(c));
  const std::string text = obms_config_text(c, "/m", "", "/w.json");
  EXPECT_NE(text.find("\ncompass_reference = \"start\"\n"), std::string::npos) << text;
  // The parsed text is obms's own config (what the daemon will run with).
  auto parsed = obms::parse_config(text, "experiment.toml");
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_TRUE(parsed->learning.compass_from_start);
  c.compass_reference = "north";
  auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--compass-reference 'north'"), std::string::npos) << r.error().message;
  c = base();
  c.compass_reference = "start";  // sonar only: nothing to measure
  r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("needs --inputs sonar+compass"), std::string::npos) << r.error().message;
}

TEST(ExperimentConfigText, TheLearnKernelReachesObmsAndIsChecked) {
  ExperimentConfig c = base();
  // No --learn-kernel: no kernel key, obms picks (auto).
  auto parsed = obms::parse_config(obms_config_text(c, "/m", "", "/w.json"), "experiment.toml");
  ASSERT_TRUE(parsed) << parsed.error().message;
  EXPECT_FALSE(parsed->learning.kernel.has_value());
  c.learn_kernel = "scalar";
  ASSERT_TRUE(validate(c));
  const std::string text = obms_config_text(c, "/m", "", "/w.json");
  EXPECT_NE(text.find("\nkernel = \"scalar\"\n"), std::string::npos) << text;
  parsed = obms::parse_config(text, "experiment.toml");
  ASSERT_TRUE(parsed) << parsed.error().message;
  ASSERT_TRUE(parsed->learning.kernel.has_value());
  EXPECT_EQ(*parsed->learning.kernel, learn::Kernel::scalar);
  c.learn_kernel = "avx";
  auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--learn-kernel 'avx'"), std::string::npos) << r.error().message;
}

TEST(ExperimentConfigText, FinishSlowdownOutOfRangeIsNamed) {
  ExperimentConfig c = base();
  c.operator_options.finish_slowdown_m = 1.5;
  EXPECT_TRUE(validate(c));
  for (double bad : {-0.1, 5.5, std::nan("")}) {
    c.operator_options.finish_slowdown_m = bad;
    auto r = validate(c);
    ASSERT_FALSE(r) << bad;
    EXPECT_EQ(r.error().code, "bad_argument");
    EXPECT_NE(r.error().message.find("--finish-slowdown"), std::string::npos) << r.error().message;
  }
}

TEST(ExperimentConfigText, ReportAndSummaryNameTheFinishSlowdown) {
  Report r;
  r.world = "obstacle";
  r.finish_slowdown_m = 1.5;
  EXPECT_EQ(to_json(r)["teaching"]["finish_slowdown_m"], 1.5);
  EXPECT_NE(summary_line(r).find("slowdown=1.50m"), std::string::npos) << summary_line(r);
  Report plain;
  plain.world = "obstacle";
  EXPECT_EQ(to_json(plain)["teaching"]["finish_slowdown_m"], 0.0);
  EXPECT_EQ(summary_line(plain).find("slowdown"), std::string::npos);
}

// "a.json,,b.json" or a trailing comma leaves an empty name in a world
// list: named as the flag's mistake, not met later as a missing file "".
TEST(ExperimentConfigText, EmptyNamesInWorldListsAreNamedByTheirFlag) {
  ExperimentConfig c = base();
  EXPECT_TRUE(validate(c));
  c.teach_worlds = {"etc/worlds/obstacle.json", ""};
  auto r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_argument");
  EXPECT_NE(r.error().message.find("--teach-world"), std::string::npos) << r.error().message;
  c = base();
  c.test_worlds = {""};
  r = validate(c);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("--test-world"), std::string::npos) << r.error().message;
}

TEST(ExperimentConfigText, ReportAndSummaryNameThePerturbationAndPreset) {
  Report r;
  r.world = "corridor";
  r.inputs = "sonar";
  r.preset = "fewshot";
  r.perturb_turn = 0.3;
  r.perturb_tau_s = 0.3;
  const auto j = to_json(r);
  EXPECT_EQ(j["teaching"]["perturb_turn"], 0.3);
  EXPECT_EQ(j["teaching"]["perturb_tau_s"], 0.3);
  EXPECT_EQ(j["preset"], "fewshot");
  const std::string line = summary_line(r);
  EXPECT_NE(line.find("perturb=0.30/tau=0.30s"), std::string::npos) << line;
  EXPECT_NE(line.find("preset=fewshot"), std::string::npos) << line;
  Report plain;
  plain.world = "corridor";
  EXPECT_EQ(summary_line(plain).find("perturb"), std::string::npos);
  EXPECT_TRUE(to_json(plain)["preset"].is_null());
  EXPECT_EQ(to_json(plain)["teaching"]["perturb_turn"], 0.0);
}

}  // namespace
}  // namespace experiment
