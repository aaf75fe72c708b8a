#include <gtest/gtest.h>

#include "proto/auth.hpp"

namespace {

// The worked example of PROTOCOL.md section 3, computed independently with
// `printf '%s' "$data" | openssl dgst -sha256 -hmac "$token"`.
TEST(Auth, MatchesThePublishedWorkedExample) {
  const std::string nonce = "5f1c0a9e3b7d4c2a8e6f1b0d9c3a7e5f2b4d6c8a0e1f3b5d7c9a2e4f6b8d0c1a";
  EXPECT_EQ(proto::auth_data(proto::Role::control, nonce), "obms-auth-v1|control|" + nonce);
  EXPECT_EQ(proto::auth_data(proto::Role::control, nonce).size(), 85u);
  EXPECT_EQ(proto::auth_response("correct horse battery staple", proto::Role::control, nonce),
            "6f021935f15861e523809f2ef4772e17c94532b57dcc5f935eec52717f8b6c36");
}

TEST(Auth, Rfc4231TestCase2) {
  EXPECT_EQ(proto::hmac_sha256_hex("Jefe", "what do ya want for nothing?"),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(Auth, RoleIsBoundIntoTheResponse) {
  const std::string nonce(64, 'a');
  EXPECT_NE(proto::auth_response("t", proto::Role::control, nonce), proto::auth_response("t", proto::Role::monitor, nonce));
}

TEST(Auth, NoncesAreFreshHex) {
  const auto a = proto::random_nonce_hex();
  const auto b = proto::random_nonce_hex();
  EXPECT_EQ(a.size(), 64u);
  EXPECT_NE(a, b);
  EXPECT_EQ(a.find_first_not_of("0123456789abcdef"), std::string::npos);
}

TEST(Auth, ConstantTimeEqual) {
  EXPECT_TRUE(proto::constant_time_equal("abc", "abc"));
  EXPECT_FALSE(proto::constant_time_equal("abc", "abd"));
  EXPECT_FALSE(proto::constant_time_equal("abc", "ab"));
}

}  // namespace
