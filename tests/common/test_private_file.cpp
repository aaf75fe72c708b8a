// common/private_file: the one check every reader of a secret uses (issue 27).
#include <gtest/gtest.h>

#include <string>

#include "common/private_file.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using obms_test::TempDir;

TEST(PrivateFile, OwnerOnlyIsAccepted) {
  TempDir dir("private-file");
  EXPECT_TRUE(common::check_private_file(dir.write("a", "x\n", 0600), "k", "bad").ok());
  EXPECT_TRUE(common::check_private_file(dir.write("b", "x\n", 0400), "k", "bad").ok());
  // An execute bit lets nobody read the secret.
  EXPECT_TRUE(common::check_private_file(dir.write("c", "x\n", 0711), "k", "bad").ok());
}

TEST(PrivateFile, ReadableByGroupOrOthersNamesFileModeAndFix) {
  TempDir dir("private-file");
  const std::string open = dir.write("open", "x\n", 0644);
  auto r = common::check_private_file(open, "auth.control_token_file", "bad_config");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_config");
  EXPECT_EQ(r.error().message, "auth.control_token_file: " + open +
                                   " is readable by group or others (mode 0644); run: chmod 600 " + open);
  const std::string group = dir.write("group", "x\n", 0640);
  r = common::check_private_file(group, "k", "bad");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("(mode 0640)"), std::string::npos) << r.error().message;
}

TEST(PrivateFile, WritableByOthersIsRefusedToo) {
  TempDir dir("private-file");
  const std::string f = dir.write("w", "x\n", 0602);
  auto r = common::check_private_file(f, "k", "bad");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("is writable by group or others (mode 0602); run: chmod 600 " + f), std::string::npos)
      << r.error().message;
}

TEST(PrivateFile, MissingFileIsNamed) {
  TempDir dir("private-file");
  auto r = common::check_private_file(dir.file("nope"), "k", "bad");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find(dir.file("nope")), std::string::npos);
}

TEST(PrivateFile, ReadGoesThroughTheCheck) {
  TempDir dir("private-file");
  auto ok = common::read_private_file(dir.write("p", "s3cret \nmore\n"), "k", "bad");
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_EQ(*ok, "s3cret");
  auto open = common::read_private_file(dir.write("o", "s3cret\n", 0604), "k", "bad");
  ASSERT_FALSE(open.ok());
  EXPECT_NE(open.error().message.find("chmod 600"), std::string::npos);
}

}  // namespace
