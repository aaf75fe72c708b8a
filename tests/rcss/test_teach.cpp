// rcss teach's pure parts: the key map, the counts line the e2e test and
// users read, and the world file's starts (bad files are clear errors).
#include <gtest/gtest.h>

#include "rcss/teach.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using rcss::TeachAction;

TEST(TeachKeys, EachProcedureStepHasAKeyAndDriveKeysAreNotTaken) {
  EXPECT_EQ(rcss::teach_action('1'), TeachAction::demonstration);
  EXPECT_EQ(rcss::teach_action('2'), TeachAction::trial);
  EXPECT_EQ(rcss::teach_action('3'), TeachAction::reset_episode);
  EXPECT_EQ(rcss::teach_action('y'), TeachAction::success);
  EXPECT_EQ(rcss::teach_action('n'), TeachAction::failure);
  EXPECT_EQ(rcss::teach_action('x'), TeachAction::discard);
  EXPECT_EQ(rcss::teach_action('c'), TeachAction::consolidate);
  EXPECT_EQ(rcss::teach_action('m'), TeachAction::save);
  EXPECT_EQ(rcss::teach_action('p'), TeachAction::place);
  EXPECT_EQ(rcss::teach_action('e'), TeachAction::estop);
  EXPECT_EQ(rcss::teach_action('r'), TeachAction::clear_stop);
  EXPECT_EQ(rcss::teach_action('?'), TeachAction::help);
  // WASD, space, q and the bytes of arrow sequences stay the keyboard's.
  for (const unsigned char b : {'w', 'a', 's', 'd', 'W', 'A', 'S', 'D', ' ', 'q', 'Q', '\x03', '\x04', '\x1b', '[', 'O'}) {
    EXPECT_EQ(rcss::teach_action(b), TeachAction::none) << int(b);
  }
}

TEST(TeachCounts, TheLineNamesEveryCount) {
  rcss::EpisodeCounts c;
  c.demonstrations = 2;
  c.discarded = 1;
  c.trials = 5;
  c.successes = 3;
  c.takeovers = 1;
  c.corrections = 1;
  EXPECT_EQ(rcss::counts_text(c, 7),
            "demos 2 (discarded 1)  trials 5  successes 3  takeovers 1  corrections 1  resets 0  units 7");
}

TEST(TeachWorld, StartsAreReadInOrderAndBadFilesNameTheProblem) {
  obms_test::TempDir dir("rcss-teach");
  auto ok = rcss::read_world_starts(dir.write("w.json", R"({"walls":[],"starts":[[0.8,0.6,90],[1,2,-45]]})"));
  ASSERT_TRUE(ok) << ok.error().message;
  ASSERT_EQ(ok->size(), 2u);
  EXPECT_DOUBLE_EQ((*ok)[1].x_m, 1.0);
  EXPECT_DOUBLE_EQ((*ok)[1].y_m, 2.0);
  EXPECT_DOUBLE_EQ((*ok)[1].heading_deg, -45.0);

  auto missing = rcss::read_world_starts(dir.file("none.json"));
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("cannot read"), std::string::npos);
  auto garbage = rcss::read_world_starts(dir.write("g.json", "{not json"));
  ASSERT_FALSE(garbage);
  EXPECT_NE(garbage.error().message.find("not a JSON world"), std::string::npos);
  auto bad = rcss::read_world_starts(dir.write("b.json", R"({"starts":[[0,0,0],[1,"x",0]]})"));
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("starts[1]"), std::string::npos) << bad.error().message;
  auto none = rcss::read_world_starts(dir.write("n.json", R"({"walls":[]})"));
  ASSERT_FALSE(none);
  EXPECT_NE(none.error().message.find("no starts"), std::string::npos);
}

}  // namespace
