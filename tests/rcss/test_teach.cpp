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

TEST(TeachButtons, DefaultsAreReassignedAndConflictsAreNamed) {
  auto b = rcss::apply_teach_buttons("trial = 9, place=none", rcss::default_js_teach_buttons(), 255, 4);
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(rcss::teach_buttons_text(*b), "success=0, failure=1, discard=2, demonstration=3, reset=6, trial=9");
  EXPECT_EQ(rcss::teach_buttons_text(rcss::default_evdev_teach_buttons()),
            "success=304, failure=305, discard=307, demonstration=308, trial=311, reset=314, place=315");
  const auto error_of = [](const std::string& spec) {
    auto r = rcss::apply_teach_buttons(spec, rcss::default_js_teach_buttons(), 255, 4);
    return r ? std::string("accepted") : r.error().message;
  };
  EXPECT_NE(error_of("jump=1").find("unknown action"), std::string::npos);
  EXPECT_NE(error_of("trial").find("no '='"), std::string::npos);
  EXPECT_NE(error_of("trial=256").find("0..255"), std::string::npos);
  EXPECT_NE(error_of("trial=-1").find("0..255"), std::string::npos);
  EXPECT_NE(error_of("trial=4").find("is the deadman"), std::string::npos);
  EXPECT_NE(error_of("trial=1,trial=2").find("given twice"), std::string::npos);
  EXPECT_NE(error_of("trial=0").find("button 0 has two actions, success and trial"), std::string::npos) << error_of("trial=0");
  // A deadman moved onto a default's button wins: that action has none.
  auto moved = rcss::apply_teach_buttons("", rcss::default_js_teach_buttons(), 255, 0);
  ASSERT_TRUE(moved) << moved.error().message;
  EXPECT_EQ(rcss::teach_buttons_text(*moved), "failure=1, discard=2, demonstration=3, trial=5, reset=6, place=7");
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
