// Retrain equals online: a session recorded while a RAN network learned
// "online" (as obms does: sonar inputs, the operator's command as target),
// retrained from the database with the recorded parameters, gives the same
// network bit for bit; other parameters give what a direct run with those
// parameters gives; a recorded reset is honoured.

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <optional>

#include "learn/model.hpp"
#include "store/retrain.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using store_test::make_sample;
using obms_test::TempDir;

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

// One online learning step exactly as obms::Learner::learn does it, on what
// obms teaches: the taught command when the sample has one (schema 5), the
// command as sent otherwise.
void learn_online(learn::Model& m, const store::Sample& s) {
  const hal::WheelCommand taught = s.taught_cmd.value_or(*s.operator_cmd);
  std::vector<double> phys(m.normalization.physical_input_dim());
  std::vector<double> x(m.normalization.network_input_dim());
  ASSERT_EQ(store::physical_inputs_by_name(m.normalization, s.frame, phys), phys.size());
  ASSERT_TRUE(m.normalization.encode_inputs(phys, x));
  std::array<double, 2> y{};
  ASSERT_TRUE(m.normalization.encode_outputs(std::array<double, 2>{taught.left_rad_s, taught.right_rad_s}, y));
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

// Issue 28: with [learning] target = "limited" the online learner learns the
// operator's command after the speed clip and slew limit, which each sample
// records as taught_*. Retrain learns that, and falls back to the command as
// sent where a sample has none (files older than schema 5), so a session
// with both kinds of samples still gives the online network bit for bit.
TEST(Retrain, TheTaughtCommandIsLearnedAndTheCommandAsSentWithoutIt) {
  TempDir dir;
  const std::string path = dir.file("taught.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), false);
  std::size_t taught = 0;
  store::SessionId id = 0;
  {
    auto opened = store::Store::open(path);
    ASSERT_TRUE(opened.ok());
    store::Store& store = **opened;
    store::SessionStart info;
    info.learner_json = *learn::model_to_string(online);
    auto sid = store.start_session(info);
    ASSERT_TRUE(sid.ok());
    id = *sid;
    for (std::uint64_t tick = 0; tick < 3000; ++tick) {
      store::Sample s = make_sample(tick);
      if (s.learning && tick >= 1000) {
        // A clip to +-1.5 rad/s: far from the +-3 rad/s operator commands.
        s.taught_cmd = hal::WheelCommand{std::clamp(s.operator_cmd->left_rad_s, -1.5, 1.5),
                                         std::clamp(s.operator_cmd->right_rad_s, -1.5, 1.5)};
        ++taught;
      }
      if (s.learning) learn_online(online, s);
      s.units = static_cast<std::uint32_t>(online.network.units());
      while (!store.offer(s)) std::this_thread::yield();
    }
    ASSERT_TRUE(store.flush().ok());
  }
  ASSERT_EQ(taught, 1000u);
  ASSERT_GT(online.network.units(), 3u);
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->observations, 1500u);
  expect_bit_identical(r->model.network, online.network);
}

// Issue 29: a demonstration ended as discarded put the online network back
// to its state at the episode's start; its samples stay in the file, marked
// with the episode, and retraining skips them, so it still gives the online
// network bit for bit.
TEST(Retrain, SamplesOfADiscardedEpisodeAreSkipped) {
  TempDir dir;
  const std::string path = dir.file("discard.db");
  learn::Model online = fresh_model(learn::RanParams::paper(), false);
  store::SessionId id = 0;
  {
    auto opened = store::Store::open(path);
    ASSERT_TRUE(opened.ok());
    store::Store& store = **opened;
    store::SessionStart info;
    info.learner_json = *learn::model_to_string(online);
    auto sid = store.start_session(info);
    ASSERT_TRUE(sid.ok());
    id = *sid;
    std::optional<learn::Model> at_start;
    store::EpisodeId episode = 0;
    for (std::uint64_t tick = 0; tick < 3000; ++tick) {
      if (tick == 1000) {
        at_start = online;
        auto e = store.begin_episode({"demonstration", std::nullopt, "ana", "", tick, make_sample(tick).frame.t, std::nullopt, 0});
        ASSERT_TRUE(e.ok());
        episode = *e;
      }
      if (tick == 2000) {
        online = *at_start;  // the discard
        ASSERT_TRUE(store.end_episode(episode, {tick - 1, make_sample(tick - 1).frame.t, "aborted", "operator", "", true, 0}).ok());
        episode = 0;
      }
      store::Sample s = make_sample(tick);
      s.episode = episode;
      if (s.learning) learn_online(online, s);
      s.units = static_cast<std::uint32_t>(online.network.units());
      while (!store.offer(s)) std::this_thread::yield();
    }
    ASSERT_TRUE(store.flush().ok());
  }
  ASSERT_GT(online.network.units(), 3u);
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->observations, 1000u);  // 2000 learning ticks kept, every other one learns
  expect_bit_identical(r->model.network, online.network);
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

// ---- The teach options (issue 11): consolidations and mirrors replay bit for bit ----

// Every RanState field, bit for bit.
void expect_same_state(const learn::Ran& a, const learn::Ran& b) {
  const learn::RanState sa = a.state();
  const learn::RanState sb = b.state();
  EXPECT_EQ(a.params(), b.params());
  EXPECT_EQ(sa.observations, sb.observations);
  EXPECT_TRUE(same_doubles(sa.centres, sb.centres)) << "centres";
  EXPECT_TRUE(same_doubles(sa.widths, sb.widths)) << "widths";
  EXPECT_TRUE(same_doubles(sa.weights, sb.weights)) << "weights";
  EXPECT_TRUE(same_doubles(sa.bias, sb.bias)) << "bias";
  EXPECT_TRUE(same_doubles(sa.linear, sb.linear)) << "linear";
  EXPECT_EQ(sa.selected, sb.selected);
  EXPECT_TRUE(same_doubles(sa.last_selected, sb.last_selected)) << "last_selected";
  EXPECT_TRUE(same_doubles(sa.input_mean, sb.input_mean)) << "input_mean";
  EXPECT_TRUE(same_doubles(sa.input_m2, sb.input_m2)) << "input_m2";
  EXPECT_TRUE(same_doubles(sa.samples, sb.samples)) << "samples";
}

learn::Mirror sonar_mirror() { return learn::Mirror{{6, 5, 4, 3, 2, 1, 0}, {1, 0}, {}}; }

// With the compass as sin/cos (inputs 7, 8): the world reflected about its
// x axis, the sine changing sign (obms::Learner::mirror_for).
learn::Mirror compass_mirror() { return learn::Mirror{{6, 5, 4, 3, 2, 1, 0, 7, 8}, {1, 0}, {7}}; }

// A fresh teach model with `mirror`; with the compass (as sin/cos) when the
// mirror has signs, as obms builds it.
learn::Model teach_model(const learn::RanParams& params, learn::Mirror mirror = {}) {
  learn::Model m = fresh_model(params, !mirror.negate_inputs.empty());
  m.mirror = std::move(mirror);
  return m;
}

// The sample for `tick` of a robot that dwells: the sonar ranges follow a
// smooth loop but change only every 6 ticks (3 learning samples), so the
// selection gate has repeats to skip; the operator steers away from the
// nearer side.
store::Sample teach_sample(std::uint64_t tick) {
  store::Sample s = make_sample(tick);
  const double t = static_cast<double>(tick / 6) * 0.03;
  for (std::size_t i = 0; i < 7; ++i) {
    const double phase = t * (1.0 + 0.13 * static_cast<double>(i)) + static_cast<double>(i);
    s.frame.sonar_range_m[i] = 1.55 + 1.3 * std::sin(phase);
  }
  if (s.operator_cmd) {
    const auto& r = s.frame.sonar_range_m;
    const double turn = 0.8 * ((r[0] + r[1]) - (r[5] + r[6]));
    s.operator_cmd = hal::WheelCommand{3.0 - turn, 3.0 + turn};
  }
  return s;
}

// One online step as obms::Learner::learn does it: learn::train (mirror included).
void train_online(learn::Model& m, const store::Sample& s) {
  const hal::WheelCommand taught = s.taught_cmd.value_or(*s.operator_cmd);
  std::vector<double> phys(m.normalization.physical_input_dim());
  std::vector<double> x(m.normalization.network_input_dim());
  ASSERT_EQ(store::physical_inputs_by_name(m.normalization, s.frame, phys), phys.size());
  ASSERT_TRUE(m.normalization.encode_inputs(phys, x));
  std::array<double, 2> y{};
  ASSERT_TRUE(m.normalization.encode_outputs(std::array<double, 2>{taught.left_rad_s, taught.right_rad_s}, y));
  (void)learn::train(m, x, y);
}

// What happens to the online learner before a tick's sample.
struct OnlineAction {
  std::uint64_t tick = 0;
  enum Kind { consolidate, load } kind = consolidate;
  std::optional<learn::Model> loaded;  ///< for load: the model that replaces the online one
};

// Records ticks [0, count) of teach_sample while `online` learns them. Before
// the sample of an action's tick the action happens online and is logged as
// obms/recording.cpp logs it: kind "model", the tick of the next sample,
// detail {"action": "consolidate"} or {"action": "load", "learner": text}.
// With `consolidate_at_end` the session ends with a consolidation (logged at
// tick `count`, the next sample that never came).
store::SessionId record_teach(store::Store& store, learn::Model& online, std::uint64_t count,
                              const std::vector<OnlineAction>& actions, bool consolidate_at_end) {
  store::SessionStart info;
  info.operator_name = "ana";
  info.learner_json = *learn::model_to_string(online);
  auto id = store.start_session(info);
  EXPECT_TRUE(id.ok());
  auto log_consolidation = [&](std::uint64_t tick) {
    auto c = online.network.consolidate();
    EXPECT_TRUE(c.ok()) << c.error().message;
    store::Event e{"model", make_sample(tick).frame.t, tick, ""};
    e.detail_json = nlohmann::json{{"action", "consolidate"}}.dump();
    EXPECT_TRUE(store.log_event(e));
  };
  for (std::uint64_t tick = 0; tick < count; ++tick) {
    for (const OnlineAction& a : actions) {
      if (a.tick != tick) continue;
      if (a.kind == OnlineAction::consolidate) {
        log_consolidation(tick);
      } else {
        online = *a.loaded;
        store::Event e{"model", make_sample(tick).frame.t, tick, ""};
        e.detail_json = nlohmann::json{{"action", "load"}, {"learner", *learn::model_to_string(online)}}.dump();
        EXPECT_TRUE(store.log_event(e));
      }
    }
    store::Sample s = teach_sample(tick);
    if (s.learning) train_online(online, s);
    s.units = static_cast<std::uint32_t>(online.network.units());
    while (!store.offer(s)) std::this_thread::yield();
  }
  if (consolidate_at_end) log_consolidation(count);
  EXPECT_TRUE(store.flush().ok());
  return *id;
}

TEST(RetrainTeach, RecordedConsolidationsMidAndEndOfSessionReplayBitForBit) {
  TempDir dir;
  const std::string path = dir.file("teach.db");
  learn::Model online = teach_model(learn::RanParams::teach());
  learn::Model before_end = online;
  store::SessionId id = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    // 1201 is an odd tick (no learning sample): the refit lands before sample 1202;
    // 2000 is a learning tick: the refit lands right before its sample.
    id = record_teach(**s, online, 3000, {{1201, OnlineAction::consolidate, {}}, {2000, OnlineAction::consolidate, {}}},
                      true);
  }
  ASSERT_GT(online.network.units(), 3u);
  ASSERT_LT(online.network.selected(), online.network.observations());  // the gate skipped the dwell repeats
  ASSERT_GT(online.network.kept_samples(), 0u);
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->observations, 1500u);
  EXPECT_EQ(r->skipped, 0u);
  EXPECT_EQ(r->consolidations, 3u);
  expect_same_state(r->model.network, online.network);

  // The events matter: without them (a fresh session replay by hand with no
  // refits) the network is a different one.
  learn::Model no_refits = teach_model(learn::RanParams::teach());
  for (std::uint64_t tick = 0; tick < 3000; ++tick) {
    const store::Sample s = teach_sample(tick);
    if (s.learning) train_online(no_refits, s);
  }
  EXPECT_FALSE(same_doubles(no_refits.network.weights(), online.network.weights()));

  // RetrainRequest::consolidate refits once more at the end.
  auto extra = store::retrain(path, {{id}, std::nullopt, false, true});
  ASSERT_TRUE(extra.ok()) << extra.error().message;
  EXPECT_EQ(extra->consolidations, 4u);
  learn::Model refit = online;
  ASSERT_TRUE(refit.network.consolidate().ok());
  expect_same_state(extra->model.network, refit.network);
}

TEST(RetrainTeach, ARecordedMirrorIsReplayedBitForBit) {
  for (const learn::Mirror& mirror : {sonar_mirror(), compass_mirror()}) {
    SCOPED_TRACE(mirror.negate_inputs.empty() ? "sonar mirror" : "mirror with the compass");
    TempDir dir;
    const std::string path = dir.file("mirror.db");
    learn::Model online = teach_model(learn::RanParams::teach(), mirror);
    store::SessionId first = 0;
    store::SessionId second = 0;
    learn::Model after_first = online;
    {
      auto s = store::Store::open(path);
      ASSERT_TRUE(s.ok());
      first = record_teach(**s, online, 1600, {{801, OnlineAction::consolidate, {}}}, true);
      after_first = online;
      second = record_teach(**s, online, 1000, {}, true);  // the network carries over
    }
    ASSERT_GT(online.network.units(), 3u);
    auto r = store::retrain(path, {{first}, std::nullopt, false});
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->model.mirror, mirror);
    EXPECT_EQ(r->observations, 800u);
    EXPECT_GT(r->model.network.observations(), 800u);  // mirrored copies learned too
    EXPECT_EQ(r->consolidations, 2u);
    expect_same_state(r->model.network, after_first.network);
    auto both = store::retrain(path, {{first, second}, std::nullopt, false});
    ASSERT_TRUE(both.ok()) << both.error().message;
    EXPECT_EQ(both->consolidations, 3u);
    expect_same_state(both->model.network, online.network);
  }
}

TEST(RetrainTeach, ALoadedModelBringsItsOwnMirror) {
  // Online, model_load replaces the whole model (obms::Learner::load): a file
  // taught without a mirror goes on learning without one, whatever the
  // session's learner had. Retraining must do the same.
  TempDir dir;
  const std::string path = dir.file("load.db");
  learn::Model online = teach_model(learn::RanParams::teach(), sonar_mirror());
  learn::Model file = teach_model(learn::RanParams::teach());  // e.g. from `ran train`: no mirror
  for (std::uint64_t tick = 5000; tick < 5600; ++tick) {
    const store::Sample s = teach_sample(tick);
    if (s.learning) train_online(file, s);
  }
  store::SessionId id = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    id = record_teach(**s, online, 1600, {{700, OnlineAction::load, file}}, false);
  }
  EXPECT_FALSE(online.mirror.enabled());
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->resets, 1u);
  EXPECT_EQ(r->model.mirror, online.mirror);
  expect_same_state(r->model.network, online.network);
}

// ---- The compass measured from the run's start ([learning] compass_reference = "start") ----

// obms's scaling with the compass from the run's start, as sin/cos.
learn::Model from_start_model() {
  learn::Normalization n = robot_normalization(false);
  learn::Normalization with;
  for (const auto& ch : n.inputs()) EXPECT_TRUE(with.add_input(ch).ok());
  EXPECT_TRUE(with.add_input({"compass_from_start_deg", learn::Encoding::angle_sincos, {}}).ok());
  for (const auto& ch : n.outputs()) EXPECT_TRUE(with.add_output(ch).ok());
  return learn::Model{learn::Ran(with.network_input_dim(), 2, learn::RanParams::teach()), with,
                      nlohmann::json::object(), {}};
}

// The teach sample with a heading that swings through +-180 deg.
store::Sample heading_sample(std::uint64_t tick) {
  store::Sample s = teach_sample(tick);
  s.frame.compass_heading_deg = std::remainder(150.0 + 60.0 * std::sin(static_cast<double>(tick) / 40.0), 360.0);
  return s;
}

// Records ticks [0, count): at each reference's tick the online learner
// starts measuring from it and (log_references) the event is logged as
// obms/control/recording.cpp logs it. Returns the session.
store::SessionId record_from_start(store::Store& store, learn::Model& online, std::uint64_t count,
                                   const std::vector<std::pair<std::uint64_t, double>>& references,
                                   bool log_references = true) {
  store::SessionStart info;
  info.operator_name = "ana";
  info.learner_json = *learn::model_to_string(online);
  auto id = store.start_session(info);
  EXPECT_TRUE(id.ok());
  double reference_deg = 0.0;
  std::vector<double> phys(online.normalization.physical_input_dim());
  std::vector<double> x(online.normalization.network_input_dim());
  for (std::uint64_t tick = 0; tick < count; ++tick) {
    for (const auto& [at, heading] : references) {
      if (at != tick) continue;
      reference_deg = heading;
      if (!log_references) continue;
      store::Event e{"model", make_sample(tick).frame.t, tick, ""};
      e.detail_json = nlohmann::json{{"action", "compass_reference"}, {"heading_deg", heading}}.dump();
      EXPECT_TRUE(store.log_event(e));
    }
    store::Sample s = heading_sample(tick);
    if (s.learning) {
      EXPECT_EQ(store::physical_inputs_by_name(online.normalization, s.frame, phys, reference_deg), phys.size());
      EXPECT_TRUE(online.normalization.encode_inputs(phys, x));
      std::array<double, 2> y{};
      EXPECT_TRUE(online.normalization.encode_outputs(
          std::array<double, 2>{s.operator_cmd->left_rad_s, s.operator_cmd->right_rad_s}, y));
      (void)learn::train(online, x, y);
    }
    s.units = static_cast<std::uint32_t>(online.network.units());
    while (!store.offer(s)) std::this_thread::yield();
  }
  EXPECT_TRUE(store.flush().ok());
  return *id;
}

TEST(RetrainCompassFromStart, TheInputIsTheHeadingMinusTheReferenceTheEncodingWraps) {
  learn::Model m = from_start_model();
  store::Sample s = heading_sample(0);
  s.frame.compass_heading_deg = 170.0;
  std::vector<double> phys(m.normalization.physical_input_dim());
  std::vector<double> x(m.normalization.network_input_dim());
  ASSERT_EQ(store::physical_inputs_by_name(m.normalization, s.frame, phys, -170.0), phys.size());
  EXPECT_EQ(phys.back(), 340.0);
  ASSERT_TRUE(m.normalization.encode_inputs(phys, x));
  EXPECT_NEAR(x[7], std::sin(-20.0 * std::numbers::pi / 180.0), 1e-12);  // 340 deg is -20 deg
  EXPECT_NEAR(x[8], std::cos(-20.0 * std::numbers::pi / 180.0), 1e-12);
}

TEST(RetrainCompassFromStart, RecordedReferencesAreReplayedBitForBitAndAMissingOneIsAnError) {
  TempDir dir;
  const std::string path = dir.file("start.db");
  learn::Model online = from_start_model();
  learn::Model unlogged = from_start_model();
  store::SessionId id = 0;
  store::SessionId without = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    // Two runs, from 150 deg and then from -120 deg (the second one mid-session).
    id = record_from_start(**s, online, 1200, {{0, 150.0}, {600, -120.0}});
    without = record_from_start(**s, unlogged, 200, {{0, 150.0}}, /*log_references=*/false);
  }
  ASSERT_GT(online.network.units(), 3u);
  auto r = store::retrain(path, {{id}, std::nullopt, false});
  ASSERT_TRUE(r.ok()) << r.error().message;
  expect_same_state(r->model.network, online.network);

  auto missing = store::retrain(path, {{without}, std::nullopt, false});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, "no_reference");
  EXPECT_NE(missing.error().message.find("session " + std::to_string(without)), std::string::npos)
      << missing.error().message;
}

TEST(RetrainCompassFromStart, AReferenceWithoutAFiniteHeadingAndMixedInputsAreRefused) {
  TempDir dir;
  const std::string path = dir.file("bad.db");
  learn::Model online = from_start_model();
  learn::Model world = teach_model(learn::RanParams::teach(), compass_mirror());  // compass_deg
  store::SessionId bad = 0;
  store::SessionId good = 0;
  store::SessionId other = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    bad = record_from_start(**s, online, 100, {{0, 10.0}});
    store::Event e{"model", make_sample(50).frame.t, 50, ""};
    e.detail_json = R"({"action": "compass_reference", "heading_deg": "north"})";
    ASSERT_TRUE((*s)->log_event(e));
    ASSERT_TRUE((*s)->flush().ok());
    good = record_from_start(**s, online, 100, {{0, 10.0}});
    other = record_teach(**s, world, 100, {}, false);
  }
  auto r = store::retrain(path, {{bad}, std::nullopt, false});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_event");
  EXPECT_NE(r.error().message.find("heading_deg"), std::string::npos) << r.error().message;
  // A later session recorded with the world's compass cannot continue a
  // network measured from the start: its readings mean something else.
  auto mixed = store::retrain(path, {{good, other}, std::nullopt, false});
  ASSERT_FALSE(mixed.ok());
  EXPECT_EQ(mixed.error().code, "bad_model");
  EXPECT_NE(mixed.error().message.find("compass_reference"), std::string::npos) << mixed.error().message;
  EXPECT_TRUE(store::retrain(path, {{good}, std::nullopt, false}).ok());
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
