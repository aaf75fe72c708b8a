// common/text: what counts as unsafe to print, and how it is escaped
// (issue 27: a client's name or note reached terminals and the log raw).
#include <gtest/gtest.h>

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "common/logging.hpp"
#include "common/text.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using common::escape_text;
using common::find_unsafe_character;

TEST(UnsafeCharacter, PrintableTextAndUtf8AreSafe) {
  EXPECT_FALSE(find_unsafe_character(""));
  EXPECT_FALSE(find_unsafe_character("rcss:alice@lab-pc ~ [x] {y} 100%"));
  EXPECT_FALSE(find_unsafe_character("Jürgen \xe2\x80\x94 \xe6\x9d\xb1\xe4\xba\xac \xf0\x9f\xa4\x96"));  // ü, em dash, 東京, robot emoji
  EXPECT_FALSE(find_unsafe_character("\xc2\xa0"));  // U+00A0, the first code point after C1
}

TEST(UnsafeCharacter, ControlsAreFoundWithTheirByteOffset) {
  auto esc = find_unsafe_character("ab\x1b[2J");
  ASSERT_TRUE(esc);
  EXPECT_EQ(esc->byte, 2u);
  EXPECT_EQ(esc->code, 0x1bu);
  auto nl = find_unsafe_character("caf\xc3\xa9\nX");  // after a two-byte é
  ASSERT_TRUE(nl);
  EXPECT_EQ(nl->byte, 5u);
  EXPECT_EQ(nl->code, 0x0au);
  EXPECT_EQ(find_unsafe_character(std::string("a\0b", 3))->code, 0x00u);
  EXPECT_EQ(find_unsafe_character("\t")->code, 0x09u);
  EXPECT_EQ(find_unsafe_character("x\x7f")->code, 0x7fu);
  auto c1 = find_unsafe_character("x\xc2\x9b" "2J");  // U+009B, CSI in its one-character form
  ASSERT_TRUE(c1);
  EXPECT_EQ(c1->byte, 1u);
  EXPECT_EQ(c1->code, 0x9bu);
  EXPECT_EQ(find_unsafe_character("\xc2\x80")->code, 0x80u);
}

TEST(UnsafeCharacter, InvalidUtf8IsFound) {
  for (const char* bad : {"\x9b", "\xff", "\xc0\x80", "\xc3", "\xe0\x80\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80",
                          "\xf0\x9f\xa4", "\xc3\x28"}) {
    auto u = find_unsafe_character(std::string("ok") + bad);
    ASSERT_TRUE(u) << "accepted: " << escape_text(bad);
    EXPECT_EQ(u->byte, 2u);
    EXPECT_FALSE(u->code);
    EXPECT_EQ(u->first_byte, static_cast<std::uint8_t>(bad[0]));
  }
}

TEST(EscapeText, EscapesEveryUnsafeCharacterVisibly) {
  EXPECT_EQ(escape_text("plain text, ü"), "plain text, ü");
  EXPECT_EQ(escape_text("a\nb\r\tc"), "a\\nb\\r\\tc");
  EXPECT_EQ(escape_text("\x1b[2J\x1b]0;pwned\x07"), "\\x1b[2J\\x1b]0;pwned\\x07");
  EXPECT_EQ(escape_text(std::string("\0\x7f", 2)), "\\x00\\x7f");
  EXPECT_EQ(escape_text("\xc2\x9b" "2J"), "\\u009b2J");
  EXPECT_EQ(escape_text("bad \xff\xc3 end"), "bad \\xff\\xc3 end");
  // The backslash is escaped too, so "\x1b" in the output only ever comes
  // from a real ESC.
  EXPECT_EQ(escape_text("\\x1b"), "\\\\x1b");
}

TEST(EscapeText, OutputIsAlwaysSafe) {
  std::string every_byte;
  for (int b = 0; b < 256; ++b) every_byte += static_cast<char>(b);
  EXPECT_FALSE(find_unsafe_character(escape_text(every_byte)));
}

// The daemon's log (stderr, journald): a line quoting a peer's text stays
// one line with no ESC in it.
TEST(Logging, PeerTextCannotForgeLinesOrReachTheTerminal) {
  obms_test::TempDir dir("logging");
  const std::string path = dir.file("log");
  std::fflush(stderr);
  const int saved = ::dup(2);
  ASSERT_GE(saved, 0);
  FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr);
  ::dup2(::fileno(f), 2);
  ASSERT_TRUE(common::setup_logging("info"));
  spdlog::info("client 3 '{}' welcomed", "eve\n2026-12-25T00:00:00.000 info [obms] FORGED\x1b[2J");
  spdlog::default_logger()->flush();
  std::fflush(stderr);
  ::dup2(saved, 2);
  ::close(saved);
  std::fclose(f);
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.find('\n'), text.size() - 1) << text;  // one line
  EXPECT_EQ(text.find('\x1b'), std::string::npos) << text;
  EXPECT_NE(text.find("'eve\\n2026-12-25T00:00:00.000 info [obms] FORGED\\x1b[2J' welcomed"), std::string::npos) << text;
}

TEST(Logging, LevelNames) {
  for (const char* l : {"trace", "debug", "info", "warn", "error", "off"}) EXPECT_TRUE(common::is_log_level(l)) << l;
  EXPECT_FALSE(common::is_log_level("verbose"));
  EXPECT_FALSE(common::is_log_level(""));
}

}  // namespace
