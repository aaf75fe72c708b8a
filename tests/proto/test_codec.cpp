#include <gtest/gtest.h>

#include <cmath>

#include "proto/codec.hpp"

namespace {

TEST(LineBuffer, CutsLinesAcrossFeedsAndStripsCarriageReturn) {
  proto::LineBuffer b(100);
  b.feed("{\"a\":1}\r\n{\"b\"");
  auto l1 = b.next_line();
  ASSERT_TRUE(l1);
  EXPECT_EQ(*l1, "{\"a\":1}");
  EXPECT_FALSE(b.next_line());
  b.feed(":2}\n\n\n{\"c\":3}\n");
  EXPECT_EQ(*b.next_line(), "{\"b\":2}");
  EXPECT_EQ(*b.next_line(), "{\"c\":3}");  // empty lines skipped
  EXPECT_FALSE(b.next_line());
  EXPECT_EQ(b.buffered(), 0u);
}

TEST(LineBuffer, LineOfExactlyTheLimitPassesOneMoreOverflows) {
  proto::LineBuffer b(10);
  b.feed(std::string(10, 'x') + "\n");
  EXPECT_EQ(b.next_line()->size(), 10u);
  EXPECT_FALSE(b.overflowed());
  b.feed(std::string(11, 'y') + "\n{}\n");
  EXPECT_FALSE(b.next_line());
  EXPECT_TRUE(b.overflowed());
  EXPECT_FALSE(b.next_line());  // framing lost: nothing after the oversize line
}

TEST(LineBuffer, UnterminatedOversizeLineIsDetectedBeforeItsNewline) {
  proto::LineBuffer b(16);
  b.feed(std::string(64, 'z'));
  EXPECT_FALSE(b.next_line());
  EXPECT_TRUE(b.overflowed());
}

TEST(Decode, ValidMessageKeepsTypeIdAndBody) {
  auto m = proto::decode(R"({"type":"ping","id":42,"x":1})");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->type, "ping");
  ASSERT_TRUE(m->id);
  EXPECT_EQ(*m->id, 42u);
  EXPECT_EQ(m->body["x"], 1);
}

TEST(Decode, MalformedLinesGetTheDocumentedCodes) {
  EXPECT_EQ(proto::decode("not json").error().code, "bad_json");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\"").error().code, "bad_json");
  EXPECT_EQ(proto::decode("[1,2]").error().code, "bad_message");
  EXPECT_EQ(proto::decode("{\"id\":1}").error().code, "bad_message");
  EXPECT_EQ(proto::decode("{\"type\":7}").error().code, "bad_message");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"id\":-1}").error().code, "bad_field");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"id\":1.5}").error().code, "bad_field");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"id\":\"a\"}").error().code, "bad_field");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"id\":1e300}").error().code, "bad_field");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"x\":NaN}").error().code, "bad_json");
  EXPECT_EQ(proto::decode("{\"type\":\"ping\",\"x\":1e999}").error().code, "bad_json");  // overflows a double
}

TEST(Fields, NumbersAreCheckedForTypeRangeAndFiniteness) {
  const auto j = proto::Json::parse(R"({"a":1.5,"s":"x","b":true,"neg":-3,"str":"1"})");
  EXPECT_DOUBLE_EQ(*proto::get_number(j, "a", 0, 2, "m"), 1.5);
  EXPECT_EQ(proto::get_number(j, "a", 0, 1, "m").error().code, "bad_field");
  EXPECT_EQ(proto::get_number(j, "missing", 0, 1, "m").error().code, "missing_field");
  EXPECT_EQ(proto::get_number(j, "str", 0, 1, "m").error().code, "bad_field");
  EXPECT_EQ(proto::get_uint(j, "neg", 10, "m").error().code, "bad_field");
  EXPECT_EQ(proto::get_uint(j, "a", 10, "m").error().code, "bad_field");
  EXPECT_TRUE(*proto::get_bool(j, "b", "m"));
  EXPECT_EQ(proto::get_bool(j, "a", "m").error().code, "bad_field");
  EXPECT_EQ(*proto::get_string(j, "s", 4, "m"), "x");
  const auto e = proto::get_number(j, "a", 0, 1, "drive");
  EXPECT_NE(e.error().message.find("drive.a"), std::string::npos);
}

TEST(Encode, OneLineWithNewlineAndInvalidUtf8Replaced) {
  proto::Json j{{"type", "x"}, {"s", std::string("a\nb\xff")}};
  const std::string line = proto::encode(j);
  EXPECT_EQ(line.back(), '\n');
  EXPECT_EQ(line.find('\n'), line.size() - 1);
  EXPECT_TRUE(proto::decode(line.substr(0, line.size() - 1)));
}

TEST(Builders, ErrorAndReplyShapes) {
  const auto e = proto::make_error(std::nullopt, "bad_json", "nope");
  EXPECT_TRUE(e["id"].is_null());
  EXPECT_EQ(e["error"]["code"], "bad_json");
  const auto r = proto::make_reply(7, proto::Json{{"k", 1}});
  EXPECT_EQ(r["id"], 7);
  EXPECT_EQ(r["result"]["k"], 1);
  const auto ev = proto::make_event("mode", proto::Json{{"mode", "idle"}});
  EXPECT_EQ(ev["type"], "event");
  EXPECT_EQ(ev["mode"], "idle");
}

}  // namespace
