// The session report (issue 29, store/episode_report.hpp): a recorded
// procedure of three demonstrations (one discarded), five trials of which
// one is taken over and corrected, read back as the paper's figures.

#include <gtest/gtest.h>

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
