// proto/text: text fields refuse control characters and invalid UTF-8
// where they are received (issue 27; PROTOCOL.md section 1, "Text fields").
#include <gtest/gtest.h>

#include <string>

#include "proto/text.hpp"

namespace {

TEST(TextField, PrintableTextPasses) {
  EXPECT_TRUE(proto::check_printable("rcss:alice@lab", "hello.name").ok());
  EXPECT_TRUE(proto::check_printable("Jürgen — 東京 🤖", "hello.name").ok());
}

TEST(TextField, ControlCharacterIsBadFieldNamingFieldCodePointAndByte) {
  auto r = proto::check_printable("eve\x1b[2J", "hello.name");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_EQ(r.error().message, "hello.name: control character U+001B at byte 3 (text fields must be printable UTF-8)");
  r = proto::check_printable("\xc3\xa9t\xc3\xa9\n", "session_start.note");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("session_start.note: control character U+000A at byte 5", 0), 0u) << r.error().message;
  r = proto::check_printable("\xc2\x85", "n");  // NEL, a C1 control
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message.rfind("n: control character U+0085 at byte 0", 0), 0u) << r.error().message;
}

TEST(TextField, InvalidUtf8IsBadFieldNamingTheByte) {
  auto r = proto::check_printable("ab\xff", "hello.name");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_EQ(r.error().message, "hello.name: invalid UTF-8 (byte 0xFF) at byte 2 (text fields must be printable UTF-8)");
}

TEST(TextField, GetTextChecksLengthThenCharacters) {
  const proto::Json j{{"name", "ok"}, {"bad", "a\tb"}, {"long", std::string(65, 'x')}, {"num", 3}};
  auto ok = proto::get_text(j, "name", 64, "hello");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(*ok, "ok");
  auto bad = proto::get_text(j, "bad", 64, "hello");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().message.rfind("hello.bad: control character U+0009 at byte 1", 0), 0u) << bad.error().message;
  EXPECT_EQ(proto::get_text(j, "long", 64, "hello").error().code, "bad_field");
  EXPECT_EQ(proto::get_text(j, "num", 64, "hello").error().code, "bad_field");
  EXPECT_EQ(proto::get_text(j, "missing", 64, "hello").error().code, "missing_field");
}

}  // namespace
