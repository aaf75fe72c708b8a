// Retrain equals online: a session recorded while a RAN network learned
// "online" (as obms does: sonar inputs, the operator's command as target),
// retrained from the database with the recorded parameters, gives the same
// network bit for bit; other parameters give what a direct run with those
// parameters gives; a recorded reset is honoured.

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <cstring>
#include <fstream>

#include "learn/model.hpp"
#include "obms/store/retrain.hpp"
#include "obms/store/store.hpp"
#include "support.hpp"

namespace {

using store_test::make_sample;
using store_test::TempDir;

// The scaling obms uses: 7 sonars on [0.1, 3] m, wheels on +-8 rad/s.
learn::Normalization robot_normalization(bool compass) {
  learn::Normalization n;
  for (int i = 0; i < 7; ++i) {
    EXPECT_TRUE(n.add_input({"sonar_" + std::to_string(i) + "_m", learn::Encoding::linear, {0.1, 3.0}}).ok());
  }
  if (compass) {
    EXPECT_TRUE(n.add_input({"compass_deg", learn::Encoding::angle_sincos, {}}).ok());
  }
  EXPECT_TRUE(n.add_output({"wheel_left_rad_s", {-8.0, 8.0}}).ok());
  EXPECT_TRUE(n.add_output({"wheel_right_rad_s", {-8.0, 8.0}}).ok());
  return n;
}

learn::Model fresh_model(const learn::RanParams& params, bool compass) {
  learn::Normalization n = robot_normalization(compass);
  return learn::Model{learn::Ran(n.network_input_dim(), 2, params), n, nlohmann::json::object(), {}};
}

// One online learning step exactly as obms::Learner::learn does it.
void learn_online(learn::Model& m, const store::Sample& s) {
  std::vector<double> phys(m.normalization.physical_input_dim());
  std::vector<double> x(m.normalization.network_input_dim());
  ASSERT_EQ(store::physical_inputs_by_name(m.normalization, s.frame, phys), phys.size());
  ASSERT_TRUE(m.normalization.encode_inputs(phys, x));
  std::array<double, 2> y{};
  ASSERT_TRUE(m.normalization.encode_outputs(std::array<double, 2>{s.operator_cmd->left_rad_s,
                                                                   s.operator_cmd->right_rad_s},
                                             y));
  (void)m.network.learn(x, y);
}

bool same_doubles(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_bit_identical(const learn::Ran& a, const learn::Ran& b) {
  EXPECT_EQ(a.units(), b.units());
  EXPECT_EQ(a.observations(), b.observations());
  EXPECT_TRUE(same_doubles(a.centres(), b.centres()));
  EXPECT_TRUE(same_doubles(a.widths(), b.widths()));
  EXPECT_TRUE(same_doubles(a.weights(), b.weights()));
  EXPECT_TRUE(same_doubles(a.bias(), b.bias()));
}

// Records `count` ticks; the learner trains on ticks with learning = 1 and an
// operator command (even ticks), and its unit count goes into every sample.
// `reset_at`: the operator resets the network before that tick.
store::SessionId record_online(store::Store& store, learn::Model& online, std::uint64_t count,
                               std::optional<std::uint64_t> reset_at = std::nullopt, bool compass = false) {
  store::SessionStart info;
  info.operator_name = "ana";
  info.learner_json = *learn::model_to_string(online);
  auto id = store.start_session(info);
  EXPECT_TRUE(id.ok());
  for (std::uint64_t tick = 0; tick < count; ++tick) {
    if (reset_at && tick == *reset_at) {
      online = fresh_model(online.network.params(), compass);
      store::Event e{"model", make_sample(tick).frame.t, tick, ""};
      e.detail_json = nlohmann::json{{"action", "reset"}, {"learner", *learn::model_to_string(online)}}.dump();
      EXPECT_TRUE(store.log_event(e));
    }
    store::Sample s = make_sample(tick);
    if (s.learning) learn_online(online, s);
    s.units = static_cast<std::uint32_t>(online.network.units());
    while (!store.offer(s)) std::this_thread::yield();
  }
  EXPECT_TRUE(store.flush().ok());
  return *id;
}

TEST(Retrain, RecordedParametersGiveTheOnlineNetworkBitForBit) {
  TempDir dir;
  const std::string path = dir.file("retrain.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), false);
  store::SessionId id = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    id = record_online(**s, online, 3000);
  }
  ASSERT_GT(online.network.units(), 3u);  // the test means something only if units were allocated
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->observations, 1500u);
  EXPECT_EQ(r->skipped, 0u);
  expect_bit_identical(r->model.network, online.network);
  EXPECT_EQ(r->model.normalization, online.normalization);
}

TEST(Retrain, TwoSessionsContinueOneNetworkAndResetsAreHonoured) {
  TempDir dir;
  const std::string path = dir.file("two.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), true);
  store::SessionId first = 0;
  store::SessionId second = 0;
  learn::Model after_first = online;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    first = record_online(**s, online, 1200, 500, true);
    after_first = online;
    second = record_online(**s, online, 800, std::nullopt, true);  // the network carries over
  }
  auto only_first = store::retrain(path, {{first}, std::nullopt, false});
  ASSERT_TRUE(only_first.ok()) << only_first.error().message;
  EXPECT_EQ(only_first->resets, 1u);
  expect_bit_identical(only_first->model.network, after_first.network);
  auto both = store::retrain(path, {{first, second}, std::nullopt, false});
  ASSERT_TRUE(both.ok());
  expect_bit_identical(both->model.network, online.network);
}

TEST(Retrain, OtherParametersEqualADirectRunWithThem) {
  TempDir dir;
  const std::string path = dir.file("other.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), false);
  store::SessionId id = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    id = record_online(**s, online, 2000);
  }
  learn::RanParams platt = learn::RanParams::platt();
  ASSERT_TRUE(platt.set("eta", 0.1).ok());
  learn::Model direct = fresh_model(platt, false);
  for (std::uint64_t tick = 0; tick < 2000; ++tick) {
    const store::Sample s = make_sample(tick);
    if (s.learning) learn_online(direct, s);
  }
  auto r = store::retrain(path, {{id}, platt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  expect_bit_identical(r->model.network, direct.network);
  EXPECT_EQ(r->model.network.params(), platt);
  EXPECT_FALSE(r->model.network.units() == online.network.units() &&
               same_doubles(r->model.network.weights(), online.network.weights()));
}

TEST(Retrain, SessionsWithoutALearnerOrUnknownIdsGiveClearErrors) {
  TempDir dir;
  const std::string path = dir.file("none.db");
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(make_sample(0)));
  }
  auto r = store::retrain(path, {{1}, std::nullopt, false});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "no_learner");
  EXPECT_NE(r.error().message.find("session 1"), std::string::npos);
  auto missing = store::retrain(path, {{7}, std::nullopt, false});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, "no_session");
  learn::RanParams bad;
  bad.gamma = 2.0;
  auto bad_params = store::retrain(path, {{1}, bad, false});
  ASSERT_FALSE(bad_params.ok());
}

}  // namespace

namespace {

// Runs a command line, returns its exit status and what it printed.
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return {-1, out};
  char buf[4096];
  std::size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST(StoreTool, RetrainExportCheckAndErrorsFromTheCommandLine) {
  TempDir dir;
  const std::string db = dir.file("tool.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), false);
  {
    auto s = store::Store::open(db);
    ASSERT_TRUE(s.ok());
    (void)record_online(**s, online, 1000);
  }
  const std::string tool = std::string(OBMS_BINARY_DIR) + "/bin/obms-store";
  const std::string model_path = dir.file("model.json");
  auto [rc, out] = run(tool + " retrain --db " + db + " --session 1 --record offline -o " + model_path);
  ASSERT_EQ(rc, 0) << out;
  auto model = learn::load_model(model_path);
  ASSERT_TRUE(model.ok()) << model.error().message;
  expect_bit_identical(model->network, online.network);

  std::tie(rc, out) = run(tool + " list --db " + db + " --models");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("offline"), std::string::npos) << out;

  const std::string csv = dir.file("s1.csv");
  std::tie(rc, out) = run(tool + " export 1 --db " + db + " -o " + csv);
  ASSERT_EQ(rc, 0) << out;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("session,tick,t_s [s]", 0), 0u) << header;

  std::tie(rc, out) = run(tool + " check --db " + db);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("integrity_check: ok"), std::string::npos) << out;
  EXPECT_NE(out.find("session 1: 1000 samples, ticks 0..999, contiguous"), std::string::npos) << out;

  std::tie(rc, out) = run(tool + " retrain --db " + db + " --session 1 --set bogus=1 -o " + dir.file("x.json"));
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("bogus"), std::string::npos) << out;
  std::tie(rc, out) = run(tool + " export 9 --db " + db + " -o " + dir.file("x.csv"));
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("no session 9"), std::string::npos) << out;
}

}  // namespace
