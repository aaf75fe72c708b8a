// Terminal bytes to keys, and keys to velocity levels.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/rcss/teleop_test_config.hpp"
#include "rcss/keyboard.hpp"

namespace {

using rcss::Key;
using rcss::KeyDecoder;

std::vector<Key> decode(KeyDecoder& d, const std::string& bytes) {
  std::vector<Key> keys;
  for (const char c : bytes) {
    if (auto k = d.feed(static_cast<unsigned char>(c))) keys.push_back(*k);
  }
  return keys;
}

TEST(KeyDecoder, ArrowKeysInBothCursorModes) {
  KeyDecoder d;
  EXPECT_EQ(decode(d, "\x1b[A\x1b[B\x1b[C\x1b[D"),
            (std::vector<Key>{Key::forward, Key::backward, Key::right, Key::left}));
  EXPECT_EQ(decode(d, "\x1bOA\x1bOD"), (std::vector<Key>{Key::forward, Key::left}));
}

TEST(KeyDecoder, WasdSpaceQuit) {
  KeyDecoder d;
  EXPECT_EQ(decode(d, "wasdWASD q\x03\x04"),
            (std::vector<Key>{Key::forward, Key::left, Key::backward, Key::right, Key::forward,
                              Key::left, Key::backward, Key::right, Key::stop, Key::quit, Key::quit,
                              Key::quit}));
}

TEST(KeyDecoder, SequenceSplitAcrossReads) {
  KeyDecoder d;
  EXPECT_TRUE(decode(d, "\x1b").empty());
  EXPECT_TRUE(d.in_sequence());
  EXPECT_TRUE(decode(d, "[").empty());
  EXPECT_EQ(decode(d, "A"), (std::vector<Key>{Key::forward}));
  EXPECT_FALSE(d.in_sequence());
}

TEST(KeyDecoder, OtherSequencesAreNotArrows) {
  KeyDecoder d;
  // Shift+Up (ESC [1;2A), Delete (ESC [3~), F1 (ESC OP): none of them moves.
  EXPECT_EQ(decode(d, "\x1b[1;2A\x1b[3~\x1bOP"), (std::vector<Key>{Key::other, Key::other, Key::other}));
  EXPECT_EQ(decode(d, "w"), (std::vector<Key>{Key::forward}));  // back in sync
}

TEST(KeyDecoder, LoneEscapeFlushes) {
  KeyDecoder d;
  EXPECT_TRUE(decode(d, "\x1b").empty());
  EXPECT_EQ(d.flush(), Key::other);
  EXPECT_EQ(decode(d, " "), (std::vector<Key>{Key::stop}));
}

TEST(KeyboardTeleop, StepsAndStop) {
  rcss::KeyboardTeleop k(rcss::test::teleop_test_config(rcss::AxisShaping{}), 0.1, 0.2);
  EXPECT_TRUE(k.apply(Key::forward));
  EXPECT_TRUE(k.apply(Key::forward));
  // linear level 0.2 -> 0.1 m/s -> 1.25 rad/s each wheel.
  EXPECT_NEAR(k.command().left_rad_s, 1.25, 1e-12);
  EXPECT_NEAR(k.command().right_rad_s, 1.25, 1e-12);
  EXPECT_TRUE(k.apply(Key::left));
  // angular 0.2 * 1.5 = 0.3 rad/s -> +/- 0.3*0.2/0.08 = 0.75.
  EXPECT_NEAR(k.command().left_rad_s, 0.5, 1e-12);
  EXPECT_NEAR(k.command().right_rad_s, 2.0, 1e-12);
  EXPECT_TRUE(k.apply(Key::stop));
  EXPECT_TRUE(k.command().is_zero());
}

TEST(KeyboardTeleop, LevelsStayOnTheGridAndSaturate) {
  rcss::KeyboardTeleop k(rcss::test::teleop_test_config(rcss::AxisShaping{}), 0.1, 0.1);
  for (int i = 0; i < 25; ++i) (void)k.apply(Key::forward);
  EXPECT_DOUBLE_EQ(k.linear_level(), 1.0);
  for (int i = 0; i < 10; ++i) (void)k.apply(Key::backward);
  EXPECT_DOUBLE_EQ(k.linear_level(), 0.0);  // exactly zero, no creeping residue
  for (int i = 0; i < 3; ++i) (void)k.apply(Key::right);
  EXPECT_NEAR(k.angular_level(), -0.3, 1e-12);
}

TEST(KeyboardTeleop, QuitStops) {
  rcss::KeyboardTeleop k(rcss::test::teleop_test_config(rcss::AxisShaping{}), 0.1, 0.1);
  (void)k.apply(Key::forward);
  EXPECT_FALSE(k.apply(Key::quit));
  EXPECT_TRUE(k.command().is_zero());
}

}  // namespace
