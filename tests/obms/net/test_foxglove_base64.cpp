// The base64 of the bridge's bytes fields (foxglove.CompressedImage data):
// RFC 4648's test vectors (section 10), every padding case, and bytes that
// are not text.
#include <gtest/gtest.h>

#include <string>

#include "obms/net/foxglove_channels.hpp"

namespace obms::foxglove {

TEST(FoxgloveBase64, EncodesTheRfc4648TestVectors) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foob"), "Zm9vYg==");
  EXPECT_EQ(base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
}

TEST(FoxgloveBase64, EncodesBinaryWithoutLineBreaks) {
  // A JPEG's start (FF D8 FF) and a NUL: no text assumptions, and a long
  // input stays on one line (JSON strings must not be wrapped).
  EXPECT_EQ(base64(std::string("\xff\xd8\xff\x00", 4)), "/9j/AA==");
  const std::string big(3000, '\x7f');
  const std::string encoded = base64(big);
  EXPECT_EQ(encoded.size(), 4000u);
  EXPECT_EQ(encoded.find('\n'), std::string::npos);
}

}  // namespace obms::foxglove
