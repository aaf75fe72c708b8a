// The teaching perturbation (DART, issue 11) end to end: the real obms
// binary (build/bin/obms as a child process) on the simulated corridor with
// the lock-step clock and a database, driven over TCP. With [teaching]
// perturb_turn > 0 the executed wheel command differs from the operator's,
// while the label the store keeps (and the learner gets) is the operator's
// command; the settings are recorded as `teaching` events; a bad [teaching]
// value stops obms at start-up with a message naming the key.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "store/reader.hpp"
#include "proto/client.hpp"
#include "tests/support/temp_dir.hpp"
#include "tools/experiment/daemon_process.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using proto::Json;

std::string write_config(const std::string& dir, const std::string& teaching) {
  const std::string path = dir + "/obms.toml";
  std::ofstream out(path);
  out << "[server]\nlisten = \"127.0.0.1:0\"\n"
      << "[control]\nclock = \"lockstep\"\nlockstep_free_run = \"pause\"\n"
      << "[teaching]\n" << teaching
      << "[model]\ndir = \"" << dir << "/models\"\n"
      << "[hal]\nbackend = \"sim\"\nworld = \"" << OBMS_SOURCE_DIR << "/etc/worlds/corridor.json\"\nseed = 3\n";
  return path;
}

std::string obms_binary() { return std::string(OBMS_BINARY_DIR) + "/bin/obms"; }

TEST(TeachingEndToEnd, ExecutedCommandDiffersWhileTheStoredLabelIsTheOperatorsCommand) {
  const obms_test::TempDir tmp("obms-teaching-e2e");
  const std::string dir = tmp.dir().string();
  const std::string db = dir + "/run.sqlite";
  const std::string config = write_config(dir, "perturb_turn = 0.3\nperturb_tau_s = 0.3\nperturb_seed = 4\n");
  auto d = experiment::DaemonProcess::start(obms_binary(), {"--config", config, "--db", db}, dir + "/obms.log", 20s);
  ASSERT_TRUE(d) << d.error().code << ": " << d.error().message;

  proto::ClientOptions o;
  o.port = (*d)->port();
  o.role = proto::Role::control;
  o.name = "teacher";
  o.timeout = 10s;
  auto c = proto::Client::connect(o);
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  ASSERT_TRUE(cl.set_mode("teleop"));
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(cl.step(tick));
  auto first = cl.telemetry_after(tick, 10s);
  ASSERT_TRUE(first);
  tick = first->tick;
  auto learning = cl.set_learning(true);
  ASSERT_TRUE(learning) << learning.error().message;
  EXPECT_EQ((*learning)["teaching"]["perturb_turn"], 0.3);
  EXPECT_EQ((*learning)["teaching"]["enabled"], true);

  // The operator drives straight on at 1.5 rad/s for 4 s.
  constexpr double kOp = 1.5;
  const double vmax = cl.welcome().max_wheel_speed_rad_s;
  int perturbed = 0;
  int differs = 0;
  int ticks = 0;
  for (int i = 0; i < 80; ++i) {
    ASSERT_TRUE(cl.drive(kOp, kOp));
    ASSERT_TRUE(cl.step(tick));
    auto t = cl.telemetry_after(tick, 10s);
    ASSERT_TRUE(t) << "no telemetry after tick " << tick;
    tick = t->tick;
    if (t->mode != "teleop") break;  // it touched a wall (not expected): judge what ran
    ++ticks;
    ASSERT_TRUE(t->operator_cmd_rad_s);
    EXPECT_EQ((*t->operator_cmd_rad_s)[0], kOp);
    EXPECT_EQ((*t->operator_cmd_rad_s)[1], kOp);
    EXPECT_LE(std::fabs(t->wheel_cmd_rad_s[0]), vmax + 1e-9);
    EXPECT_LE(std::fabs(t->wheel_cmd_rad_s[1]), vmax + 1e-9);
    if (t->perturb_rad_s) {
      ++perturbed;
      EXPECT_EQ((*t->perturb_rad_s)[0], -(*t->perturb_rad_s)[1]);
    }
    if (std::fabs(t->wheel_cmd_rad_s[0] - kOp) > 0.05 || std::fabs(t->wheel_cmd_rad_s[1] - kOp) > 0.05) ++differs;
  }
  ASSERT_GE(ticks, 40);
  EXPECT_EQ(perturbed, ticks);  // every tick with a fresh, non-neutral command while teaching
  EXPECT_GE(differs, ticks / 2);
  auto st = cl.request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["teaching"]["perturb_turn"], 0.3);
  EXPECT_NEAR((*st)["teaching"]["sigma_rad_s"].get<double>(), 0.3 * vmax, 1e-9);
  const auto session = (*st)["session"].get<std::int64_t>();
  const auto observations = (*st)["model"]["observations"].get<std::uint64_t>();

  // Switched off at run time: recorded, and the robot gets the operator's command.
  proto::TeachingSettings settings;
  settings.perturb_turn = 0.0;
  auto off = cl.set_learning(true, settings);
  ASSERT_TRUE(off) << off.error().message;
  EXPECT_EQ((*off)["teaching"]["enabled"], false);
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(cl.drive(kOp, kOp));
    ASSERT_TRUE(cl.step(tick));
    auto t = cl.telemetry_after(tick, 10s);
    ASSERT_TRUE(t);
    tick = t->tick;
    EXPECT_FALSE(t->perturb_rad_s);
  }
  cl.close();
  EXPECT_EQ((*d)->stop(), 0);  // SIGTERM: the store is flushed

  auto reader = store::Reader::open(db);
  ASSERT_TRUE(reader) << reader.error().message;
  auto cursor = reader->samples(session, /*learning_only=*/true);
  ASSERT_TRUE(cursor) << cursor.error().message;
  store::Sample s;
  std::uint64_t learned = 0;
  int executed_differs = 0;
  for (;;) {
    auto more = cursor->next(s);
    ASSERT_TRUE(more) << more.error().message;
    if (!*more) break;
    ++learned;
    ASSERT_TRUE(s.operator_cmd);
    // The label: exactly what the operator sent, never the perturbed command.
    EXPECT_EQ(s.operator_cmd->left_rad_s, kOp);
    EXPECT_EQ(s.operator_cmd->right_rad_s, kOp);
    if (std::fabs(s.wheel_cmd.left_rad_s - kOp) > 0.05 || std::fabs(s.wheel_cmd.right_rad_s - kOp) > 0.05) {
      ++executed_differs;
    }
  }
  EXPECT_GE(learned, static_cast<std::uint64_t>(ticks));
  EXPECT_GE(observations, static_cast<std::uint64_t>(ticks));
  EXPECT_GE(executed_differs, ticks / 2);

  auto events = reader->events(session);
  ASSERT_TRUE(events) << events.error().message;
  std::vector<Json> teaching;
  for (const auto& e : *events) {
    if (e.kind == "teaching") teaching.push_back(Json::parse(e.detail_json));
  }
  ASSERT_EQ(teaching.size(), 2u);
  EXPECT_EQ(teaching[0]["cause"], "session_start");
  EXPECT_EQ(teaching[0]["perturb_turn"], 0.3);
  EXPECT_EQ(teaching[0]["perturb_tau_s"], 0.3);
  EXPECT_EQ(teaching[0]["perturb_seed"], 4);
  EXPECT_EQ(teaching[0]["enabled"], true);
  EXPECT_EQ(teaching[1]["cause"], "set_learning");
  EXPECT_EQ(teaching[1]["perturb_turn"], 0.0);
  EXPECT_EQ(teaching[1]["enabled"], false);
}

TEST(TeachingEndToEnd, BadTeachingValueStopsObmsAtStartUpNamingTheKey) {
  const obms_test::TempDir tmp("obms-teaching-bad");
  const std::string dir = tmp.dir().string();
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"perturb_turn = 0.8\n", "teaching.perturb_turn"},
           {"perturb_tau_s = 0\n", "teaching.perturb_tau_s"},
           {"perturb_max = 0.9\n", "teaching.perturb_max"},
           {"perturb_noise = 1\n", "teaching.perturb_noise"}}) {
    const std::string config = write_config(dir, text);
    const std::string log = dir + "/" + key + ".log";
    auto d = experiment::DaemonProcess::start(obms_binary(), {"--config", config}, log, 20s);
    ASSERT_FALSE(d) << text;
    EXPECT_EQ(d.error().code, "daemon_exited");
    EXPECT_NE(d.error().message.find("status 2"), std::string::npos) << d.error().message;
    EXPECT_NE(d.error().message.find(key), std::string::npos) << d.error().message;
    EXPECT_NE(d.error().message.find(config), std::string::npos) << d.error().message;
  }
}

}  // namespace
