// common::TomlTable: the strict reader every config file goes through.
#include <gtest/gtest.h>

#include <cstdint>

#include "common/toml_reader.hpp"

namespace {

using common::NumberRange;
using common::TomlOrigin;
using common::TomlTable;

toml::table parsed(std::string_view text) {
  auto r = common::parse_toml(text, TomlOrigin{"t.toml"});
  EXPECT_TRUE(r) << r.error().message;
  return r ? std::move(*r) : toml::table{};
}

TEST(TomlReader, UnknownKeyNamesFileTableKeyAndTheKnownKeys) {
  const auto root = parsed("[drive.limits]\nspedd = 2\n");
  const TomlTable top(root, {"robot.toml"}, "");
  auto drive = top.table("drive");
  ASSERT_TRUE(drive);
  auto limits = drive->table("limits");
  ASSERT_TRUE(limits);
  auto r = limits->only({"speed", "accel"});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_config");
  EXPECT_EQ(r.error().message, "robot.toml: [drive.limits] unknown key 'spedd' (known: speed, accel)");
  EXPECT_TRUE(limits->only({"spedd"}));
}

TEST(TomlReader, RootKeysHaveNoTablePartAndTheCodeIsTheCallers) {
  const auto root = parsed("colour = 1\n");
  const TomlTable top(root, {"rcss.toml", "config"}, "");
  auto r = top.only({"connect"});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "config");
  EXPECT_EQ(r.error().message, "rcss.toml: unknown key 'colour' (known: connect)");
}

TEST(TomlReader, TypedGettersLeaveDefaultsWhenAbsentAndNameTheKeyOnTypeErrors) {
  const auto root = parsed("[a]\nflag = 1\nname = \"x\"\nrate = 5\n");
  const TomlTable a(root.get_as<toml::table>("a"), {"f.toml"}, "a");
  double absent = 7.0;
  ASSERT_TRUE(a.get("missing", absent));
  EXPECT_EQ(absent, 7.0);
  double rate = 0.0;
  ASSERT_TRUE(a.get("rate", rate));  // an integer is a number
  EXPECT_EQ(rate, 5.0);
  std::string name;
  ASSERT_TRUE(a.get("name", name));
  EXPECT_EQ(name, "x");
  bool flag = false;
  auto r = a.get("flag", flag);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "f.toml: a.flag: expected true or false, got an integer");
  int as_int = 0;
  auto s = a.get("name", as_int);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message, "f.toml: a.name: expected an integer, got a string");
}

TEST(TomlReader, RangesAreCheckedAndTheMessageGivesBoundsAndValue) {
  const auto root = parsed("hz = 1\nn = 300\nbig = -1\nx = nan\n");
  const TomlTable t(root, {"f.toml"}, "");
  double hz = 20.0;
  auto r = t.get("hz", hz, NumberRange::closed(2.0, 200.0));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "f.toml: hz: must be in [2, 200], got 1");
  EXPECT_EQ(hz, 20.0);  // untouched on error
  auto p = t.get("big", hz, NumberRange::above(0.0));
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().message, "f.toml: big: must be > 0, got -1");
  std::uint8_t n = 0;
  auto q = t.get("n", n);
  ASSERT_FALSE(q);
  EXPECT_EQ(q.error().message, "f.toml: n: expected an integer in 0..255, got 300");
  std::size_t unsigned_value = 0;
  EXPECT_FALSE(t.get("big", unsigned_value));  // negative into an unsigned
  auto nan = t.get("x", hz);
  ASSERT_FALSE(nan);
  EXPECT_EQ(nan.error().message, "f.toml: x: number is not finite");
}

TEST(TomlReader, RequiredKeysAndTablesOfTables) {
  const auto root = parsed("[[b.devices]]\ntype = \"srf08\"\n[[b.devices]]\nkind = 2\n");
  const TomlTable b(root.get_as<toml::table>("b"), {"f.toml"}, "b");
  auto devices = b.tables("devices");
  ASSERT_TRUE(devices);
  ASSERT_EQ(devices->size(), 2u);
  std::string type;
  ASSERT_TRUE((*devices)[0].get_required("type", type));
  EXPECT_EQ(type, "srf08");
  auto missing = (*devices)[1].get_required("type", type);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().message, "f.toml: [b.devices[1]] missing required key 'type'");
  auto not_tables = TomlTable(root, {"f.toml"}, "").tables("b");
  ASSERT_FALSE(not_tables);
  EXPECT_EQ(not_tables.error().message, "f.toml: b: expected [[b]] tables");
}

TEST(TomlReader, AnAbsentTableReadsAsEmptyAndAWrongTypeIsAnError) {
  const auto root = parsed("joystick = 3\n");
  const TomlTable top(root, {"f.toml"}, "");
  auto absent = top.table("monitor");
  ASSERT_TRUE(absent);
  EXPECT_EQ(absent->raw(), nullptr);
  EXPECT_TRUE(absent->only({}));
  auto wrong = top.table("joystick");
  ASSERT_FALSE(wrong);
  EXPECT_EQ(wrong.error().message, "f.toml: joystick: expected a table, got an integer");
}

TEST(TomlReader, SyntaxErrorsNameFileLineAndColumn) {
  auto r = common::parse_toml("a = 1\nb = = 2\n", TomlOrigin{"bad.toml", "config"});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "config");
  EXPECT_EQ(r.error().message.rfind("bad.toml:2:", 0), 0u) << r.error().message;
}

TEST(TomlReader, WithoutAFileNameTheMessageStartsAtTheTable) {
  const auto root = parsed("[boards.mcm]\nbuad = 1\n");
  const TomlTable boards(root.get_as<toml::table>("boards"), {""}, "boards");
  auto named = boards.named_tables();
  ASSERT_TRUE(named);
  ASSERT_EQ(named->size(), 1u);
  EXPECT_EQ((*named)[0].first, "mcm");
  auto r = (*named)[0].second.only({"kind", "baud"});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "[boards.mcm] unknown key 'buad' (known: kind, baud)");
}

}  // namespace
