// Episodes (issue 29, PROTOCOL.md section 7.2) on a supervisor driven tick
// by tick: each kind applies its rule (mode, learning), a takeover turns the
// rest of a trial into a learned correction and fails the trial, and a
// discarded demonstration leaves the network exactly as it was before it.

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "learn/model.hpp"
#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using testing::Harness;

constexpr std::uint64_t kEpisodeOperator = 7;

struct SampleLog final : store::SampleSink {
  bool offer(const store::Sample& s) noexcept override {
    samples.push_back(s);
    return true;
  }
  std::vector<store::Sample> samples;
};

bool same_doubles(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Two situations, two answers, as in test_supervisor's learning test;
// `flip` teaches the opposite, so a second demonstration changes the network.
void demonstrate(Harness& h, std::uint64_t& seq, int ticks, bool flip = false, double ahead = 0.5) {
  for (int i = 0; i < ticks; ++i) {
    const bool close = (i % 2 == 0) != flip;
    h.robot.next_frame.sonar_range_m[3] = close ? ahead : 2.5;
    h.robot.next_frame.sonar_range_m[1] = flip ? 0.4 + 0.05 * (i % 7) : 2.0;
    ASSERT_TRUE(h.drive(kEpisodeOperator, seq++, close ? 1.0 : 3.0, close ? 3.0 : 1.0));
    h.tick();
  }
}

void ready(Harness& h) {
  h.board.set_lease(kEpisodeOperator);
  h.tick();
}

proto::Json start(Harness& h, const char* kind) { return h.request(kEpisodeOperator, "episode_start", {{"kind", kind}}); }

TEST(Episodes, ADemonstrationIsTeleopWithLearningOnAndItsSamplesNameIt) {
  SampleLog log;
  Harness h(Config{}, &log);
  ready(h);
  const auto r = start(h, "demonstration");
  ASSERT_EQ(r["type"], "reply") << r.dump();
  const std::int64_t id = r["result"]["episode"]["id"];
  EXPECT_EQ(h.supervisor->mode_name(), "teleop");
  EXPECT_TRUE(h.supervisor->snapshot().learning);
  EXPECT_EQ(h.supervisor->snapshot().episode.id, id);
  ASSERT_TRUE(h.drive(kEpisodeOperator, 1, 0.0, 0.0));
  h.tick();
  std::uint64_t seq = 2;
  demonstrate(h, seq, 20);
  EXPECT_GT(h.learner->units(), 0u);
  const auto e = h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}});
  ASSERT_EQ(e["type"], "reply") << e.dump();
  EXPECT_EQ(e["result"]["episode"]["start_tick"], 2);
  EXPECT_EQ(e["result"]["episode"]["end_tick"], 22);
  EXPECT_EQ(e["result"]["counts"]["demonstrations"], 1);
  // The robot stops at the end of an episode, and nothing learns any more.
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_FALSE(h.supervisor->snapshot().learning);
  EXPECT_EQ(h.supervisor->snapshot().episode.id, 0);
  h.tick();
  for (const auto& s : log.samples) EXPECT_EQ(s.episode, s.tick >= 2 && s.tick <= 22 ? id : 0) << "tick " << s.tick;
}

TEST(Episodes, DiscardingADemonstrationRestoresTheNetworkBitForBit) {
  Harness h;
  ready(h);
  ASSERT_EQ(start(h, "demonstration")["type"], "reply");
  ASSERT_TRUE(h.drive(kEpisodeOperator, 1, 0.0, 0.0));
  h.tick();
  std::uint64_t seq = 2;
  demonstrate(h, seq, 30);
  ASSERT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}})["type"], "reply");
  const learn::Model before = h.learner->model();
  const std::string before_text = *learn::model_to_string(before);
  ASSERT_GT(before.network.units(), 0u);

  // A demonstration that went wrong: it teaches the opposite and adds units.
  ASSERT_EQ(start(h, "demonstration")["type"], "reply");
  ASSERT_TRUE(h.drive(kEpisodeOperator, seq++, 0.0, 0.0));
  h.tick();
  demonstrate(h, seq, 30, /*flip=*/true, 0.2);
  ASSERT_NE(*learn::model_to_string(h.learner->model()), before_text);
  ASSERT_GT(h.learner->units(), before.network.units());
  const auto e = h.request(kEpisodeOperator, "episode_end", {{"outcome", "aborted"}, {"discard", true}});
  ASSERT_EQ(e["type"], "reply") << e.dump();
  EXPECT_EQ(e["result"]["episode"]["discarded"], true);
  EXPECT_EQ(e["result"]["counts"]["demonstrations"], 1);
  EXPECT_EQ(e["result"]["counts"]["discarded"], 1);

  const learn::Model& after = h.learner->model();
  EXPECT_EQ(after.network.units(), before.network.units());
  EXPECT_EQ(after.network.observations(), before.network.observations());
  EXPECT_EQ(after.network.selected(), before.network.selected());
  EXPECT_EQ(after.network.kept_samples(), before.network.kept_samples());
  EXPECT_TRUE(same_doubles(after.network.centres(), before.network.centres()));
  EXPECT_TRUE(same_doubles(after.network.widths(), before.network.widths()));
  EXPECT_TRUE(same_doubles(after.network.weights(), before.network.weights()));
  EXPECT_TRUE(same_doubles(after.network.bias(), before.network.bias()));
  EXPECT_EQ(*learn::model_to_string(after), before_text);
}

TEST(Episodes, ATrialIsAutonomousWithoutLearningAndADriveTakesItOverAsALearnedCorrection) {
  Harness h;
  ready(h);
  ASSERT_EQ(start(h, "trial")["error"]["code"], "no_model");  // nothing learned yet: not opened
  EXPECT_EQ(h.supervisor->snapshot().episode.id, 0);
  ASSERT_EQ(start(h, "demonstration")["type"], "reply");
  ASSERT_TRUE(h.drive(kEpisodeOperator, 1, 0.0, 0.0));
  h.tick();
  std::uint64_t seq = 2;
  demonstrate(h, seq, 30);
  ASSERT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}})["type"], "reply");

  const auto t = start(h, "trial");
  ASSERT_EQ(t["type"], "reply") << t.dump();
  const std::int64_t trial = t["result"]["episode"]["id"];
  EXPECT_EQ(h.supervisor->mode_name(), "autonomous");
  EXPECT_FALSE(h.supervisor->snapshot().learning);
  const auto observations = h.learner->observations();
  h.ticks(5);  // the network drives and learns nothing
  EXPECT_EQ(h.learner->observations(), observations);
  EXPECT_EQ(h.request(kEpisodeOperator, "set_learning", {{"on", true}})["error"]["code"], "illegal_transition");

  // A neutral command (the latch after idle) is no takeover; a real one is.
  ASSERT_TRUE(h.drive(kEpisodeOperator, seq++, 0.0, 0.0));
  h.tick();
  EXPECT_EQ(h.supervisor->snapshot().episode.kind, EpisodeKind::trial);
  ASSERT_TRUE(h.drive(kEpisodeOperator, seq++, -1.0, 1.0));  // the operator takes over
  h.tick();
  const Snapshot& s = h.supervisor->snapshot();
  EXPECT_EQ(s.episode.kind, EpisodeKind::correction);
  EXPECT_EQ(s.episode.parent, trial);
  EXPECT_TRUE(s.learning);
  EXPECT_EQ(h.learner->observations(), observations + 1);  // the takeover's tick is learned
  EXPECT_EQ(s.episodes.trials, 1u);
  EXPECT_EQ(s.episodes.takeovers, 1u);
  EXPECT_EQ(s.episodes.successes, 0u);
  const auto c = h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}});
  ASSERT_EQ(c["type"], "reply") << c.dump();
  EXPECT_EQ(c["result"]["episode"]["kind"], "correction");
  EXPECT_EQ(c["result"]["episode"]["parent"], trial);
  EXPECT_EQ(c["result"]["counts"]["corrections"], 1);

  // set_mode teleop during a trial is a takeover as well; a trial that
  // ends on its own with success counts as one.
  ASSERT_EQ(start(h, "trial")["type"], "reply");
  ASSERT_EQ(h.request(kEpisodeOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  EXPECT_EQ(h.supervisor->snapshot().episode.kind, EpisodeKind::correction);
  ASSERT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "failure"}})["type"], "reply");
  ASSERT_EQ(start(h, "trial")["type"], "reply");
  h.ticks(3);
  const auto ok = h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}});
  EXPECT_EQ(ok["result"]["counts"]["trials"], 3);
  EXPECT_EQ(ok["result"]["counts"]["successes"], 1);
  EXPECT_EQ(ok["result"]["counts"]["takeovers"], 2);
}

TEST(Episodes, TheRulesRefuseWhatWouldMislabelAnEpisode) {
  Harness h;
  ready(h);
  EXPECT_EQ(start(h, "correction")["error"]["code"], "bad_field");
  EXPECT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}})["error"]["code"], "illegal_transition");
  ASSERT_EQ(start(h, "reset")["type"], "reply");
  EXPECT_EQ(h.supervisor->mode_name(), "teleop");
  EXPECT_FALSE(h.supervisor->snapshot().learning);
  EXPECT_EQ(start(h, "demonstration")["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kEpisodeOperator, "set_learning", {{"on", true}})["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kEpisodeOperator, "set_mode", {{"mode", "autonomous"}})["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kEpisodeOperator, "model_reset")["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}, {"discard", true}})["error"]["code"],
            "bad_field");
  EXPECT_EQ(h.request(kEpisodeOperator, "episode_end", {{"outcome", "won"}})["error"]["code"], "bad_field");
  EXPECT_EQ(h.request(99, "episode_end", {{"outcome", "success"}})["error"]["code"], "forbidden");
  const auto e = h.request(kEpisodeOperator, "episode_end", {{"outcome", "success"}, {"note", "back at the door"}});
  ASSERT_EQ(e["type"], "reply") << e.dump();
  EXPECT_EQ(e["result"]["counts"]["resets"], 1);
  EXPECT_EQ(e["result"]["episode"]["reason"], "operator");
  EXPECT_EQ(e["result"]["episode"]["note"], "back at the door");
}

}  // namespace
}  // namespace obms
