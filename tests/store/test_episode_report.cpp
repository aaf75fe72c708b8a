// The session report (issue 29, store/episode_report.hpp): a recorded
// procedure of three demonstrations (one discarded), five trials of which
// one is taken over and corrected, read back as the paper's figures.

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "store/csv.hpp"
#include "store/episode_report.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using obms_test::TempDir;

struct Recorder {
  store::Store& store;
  std::uint64_t tick = 0;
  std::uint32_t units = 0;

  // `ticks` samples of one episode; `grow` units are added over it.
  store::EpisodeId episode(const std::string& kind, int ticks, std::uint32_t grow, const std::string& outcome,
                           const std::string& reason = "operator", bool discard = false,
                           std::optional<store::EpisodeId> parent = std::nullopt) {
    const std::uint32_t before = units;
    auto id = store.begin_episode({kind, parent, "ana", "", tick, std::chrono::milliseconds(50 * tick),
                                   hal::Pose2D{0.5, 0.5, 0.0}, units});
    EXPECT_TRUE(id.ok());
    for (int i = 0; i < ticks; ++i, ++tick) {
      store::Sample s = store_test::make_sample(tick);
      s.episode = *id;
      s.pose = hal::Pose2D{0.5 + 0.1 * i, 0.5, 0.0};
      if (grow > 0 && i == ticks / 2) units += grow;
      s.units = units;
      while (!store.offer(s)) std::this_thread::yield();
    }
    if (discard) units = before;
    EXPECT_TRUE(store.end_episode(*id, {tick - 1, std::chrono::milliseconds(50 * (tick - 1)), outcome, reason, "",
                                        discard, units})
                    .ok());
    return *id;
  }
};

TEST(EpisodeReport, DemonstrationsTrialsRoundsAndTheSuccessInterval) {
  TempDir dir;
  const std::string path = dir.file("report.db");
  store::SessionId session = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto id = (*s)->start_session({});
    ASSERT_TRUE(id.ok());
    session = *id;
    Recorder r{**s};
    r.episode("demonstration", 20, 5, "success");
    r.episode("demonstration", 20, 4, "aborted", "operator", /*discard=*/true);  // re-recorded:
    r.episode("demonstration", 20, 3, "success");
    r.episode("reset", 5, 0, "success");
    r.episode("trial", 10, 0, "success");
    const auto taken = r.episode("trial", 10, 0, "failure", "takeover");
    r.episode("correction", 10, 2, "success", "operator", false, taken);
    r.episode("trial", 10, 0, "success");
    r.episode("trial", 10, 0, "failure");
    r.episode("trial", 10, 0, "success");
    ASSERT_TRUE((*s)->flush().ok());
  }
  auto reader = store::Reader::open(path);
  ASSERT_TRUE(reader.ok());
  auto r = store::session_report(*reader, session);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->demos, 2u);
  EXPECT_EQ(r->discarded, 1u);
  EXPECT_EQ(r->units_after_demos, 8u);  // 5 + 3: the discarded one's 4 were undone
  EXPECT_EQ(r->trials, 5u);
  EXPECT_EQ(r->successes, 3u);
  EXPECT_EQ(r->takeovers, 1u);
  EXPECT_EQ(r->corrections, 1u);
  EXPECT_EQ(r->units, 10u);
  EXPECT_DOUBLE_EQ(r->success_rate, 0.6);
  // Wilson 95 % for 3 of 5: 0.2307 .. 0.8824.
  EXPECT_NEAR(r->interval[0], 0.2307, 1e-3);
  EXPECT_NEAR(r->interval[1], 0.8824, 1e-3);
  // Round 0: the two trials before the correction; round 1: the three after it.
  ASSERT_EQ(r->rounds.size(), 2u);
  EXPECT_EQ(r->rounds[0].trials, 2u);
  EXPECT_EQ(r->rounds[0].successes, 1u);
  EXPECT_EQ(r->rounds[0].units, 8u);
  EXPECT_EQ(r->rounds[1].trials, 3u);
  EXPECT_EQ(r->rounds[1].successes, 2u);
  EXPECT_EQ(r->rounds[1].units, 10u);
  ASSERT_EQ(r->episodes.size(), 10u);
  EXPECT_EQ(r->episodes[0].path.size(), 20u);  // 0.1 m apart, every sample kept
  const std::string report_text = store::report_json(*r);
  EXPECT_NE(report_text.find("\"success_interval\""), std::string::npos);
  EXPECT_NE(store::report_tables(*r).find("3 successes"), std::string::npos);

  std::ostringstream csv;
  auto rows = store::export_episodes_csv(path, session, csv);
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  EXPECT_EQ(*rows, 10u);
  EXPECT_NE(csv.str().find("\"correction\""), std::string::npos);
}

// obms-store report --plots: the figures' data, as tools/plots/episodes.py
// reads it; and a study over two sessions read as one.
TEST(EpisodeReport, PlotDataHoldsEveryPathPointAndTheGrowthAndSessionsJoin) {
  TempDir dir;
  const std::string path = dir.file("plots.db");
  std::vector<store::SessionId> sessions;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    Recorder r{**(s)};
    auto first = (*s)->start_session({});
    ASSERT_TRUE(first.ok());
    sessions.push_back(*first);
    r.episode("demonstration", 20, 5, "success");
    r.episode("trial", 10, 0, "failure", "collision");
    ASSERT_TRUE((*s)->end_session(std::chrono::milliseconds(50 * r.tick)).ok());
    auto second = (*s)->start_session({});  // obms restarted with the network
    ASSERT_TRUE(second.ok());
    sessions.push_back(*second);
    r.tick = 0;
    r.episode("trial", 10, 0, "success", "goal");
    ASSERT_TRUE((*s)->flush().ok());
  }
  auto reader = store::Reader::open(path);
  ASSERT_TRUE(reader.ok());
  auto one = store::session_report(*reader, sessions.front());
  ASSERT_TRUE(one.ok()) << one.error().message;
  ASSERT_TRUE(store::write_report_data(*one, dir.file("plots")).ok());
  std::ifstream paths(dir.file("plots/paths.csv"));
  std::string line;
  std::getline(paths, line);
  EXPECT_EQ(line, "episode,kind,outcome,round,point,x_m,y_m");
  std::getline(paths, line);
  EXPECT_EQ(line, std::to_string(one->episodes[0].row.id) + ",demonstration,success,-1,0,0.500,0.500");
  int rows = 1;
  std::string last;
  while (std::getline(paths, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 30);  // 20 + 10 samples 0.1 m apart: every one is a point
  EXPECT_EQ(last, std::to_string(one->episodes[1].row.id) + ",trial,failure,0,9,1.400,0.500");
  std::ifstream growth(dir.file("plots/growth.csv"));
  std::getline(growth, line);
  EXPECT_EQ(line, "tick,units");
  std::getline(growth, line);
  EXPECT_EQ(line, "0,0");
  std::getline(growth, line);
  EXPECT_EQ(line, "10,5");  // the demonstration's units arrived halfway
  EXPECT_FALSE(std::getline(growth, line));
  EXPECT_TRUE(std::ifstream(dir.file("plots/report.json")).good());

  auto both = store::session_report(*reader, sessions);
  ASSERT_TRUE(both.ok()) << both.error().message;
  EXPECT_EQ(both->sessions, sessions);
  EXPECT_EQ(both->demos, 1u);
  EXPECT_EQ(both->units_after_demos, 5u);
  EXPECT_EQ(both->trials, 2u);
  EXPECT_EQ(both->successes, 1u);
  ASSERT_EQ(both->rounds.size(), 1u);  // nothing learned between the sessions' trials
  EXPECT_EQ(both->rounds[0].trials, 2u);
  // The second session's ticks continue after the first's.
  ASSERT_FALSE(both->growth.empty());
  EXPECT_GT(both->growth.back()[0], one->growth.back()[0]);
  EXPECT_FALSE(store::session_report(*reader, std::vector<store::SessionId>{}).ok());
}

TEST(EpisodeReport, AnUnknownSessionIsAnErrorNamingIt) {
  TempDir dir;
  const std::string path = dir.file("empty.db");
  { ASSERT_TRUE(store::Store::open(path).ok()); }
  auto reader = store::Reader::open(path);
  ASSERT_TRUE(reader.ok());
  auto r = store::session_report(*reader, 7);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "no_session");
}

}  // namespace
