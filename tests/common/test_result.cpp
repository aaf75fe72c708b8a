#include <gtest/gtest.h>

#include "common/result.hpp"

namespace {
common::Result<int> parse_positive(int v) {
  if (v <= 0) return common::fail("range", "value must be positive");
  return v;
}
common::Result<void> check(bool good) {
  if (!good) return common::fail("bad", "not good");
  return {};
}
}  // namespace

TEST(Result, HoldsValueOrError) {
  auto good = parse_positive(3);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 3);
  auto bad = parse_positive(-1);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "range");
  EXPECT_EQ(bad.error().message, "value must be positive");
}

TEST(Result, VoidCarriesOnlyAnError) {
  EXPECT_TRUE(check(true).ok());
  auto r = check(false);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad");
}
