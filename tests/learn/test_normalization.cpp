// Normalisation: physical <-> [-1, 1] (learn/README.md, "Normalisation").
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "learn/normalization.hpp"

namespace {

using learn::Encoding;
using learn::Normalization;
using learn::Range;

TEST(Normalization, LinearMapsRangeEndsAndCentreAndClamps) {
  Normalization n;
  ASSERT_TRUE(n.add_input({"sonar_m", Encoding::linear, Range{0.0, 4.0}}).ok());
  double net[1];
  const double lo[] = {0.0}, mid[] = {2.0}, hi[] = {4.0}, q[] = {1.0}, over[] = {9.0}, under[] = {-1.0};
  ASSERT_TRUE(n.encode_inputs(lo, net));
  EXPECT_EQ(net[0], -1.0);
  ASSERT_TRUE(n.encode_inputs(mid, net));
  EXPECT_EQ(net[0], 0.0);
  ASSERT_TRUE(n.encode_inputs(hi, net));
  EXPECT_EQ(net[0], 1.0);
  ASSERT_TRUE(n.encode_inputs(q, net));
  EXPECT_EQ(net[0], -0.5);
  ASSERT_TRUE(n.encode_inputs(over, net));
  EXPECT_EQ(net[0], 1.0);
  ASSERT_TRUE(n.encode_inputs(under, net));
  EXPECT_EQ(net[0], -1.0);
}

TEST(Normalization, IdentityIsBitExact) {
  const Normalization n = Normalization::identity(3, 2);
  EXPECT_EQ(n.network_input_dim(), 3u);
  EXPECT_EQ(n.output_dim(), 2u);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const double in[] = {u(rng), u(rng) * 1e-20, -0.0};
    double net[3];
    ASSERT_TRUE(n.encode_inputs(in, net));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(net[k], in[k]);
    double phys[2];
    ASSERT_TRUE(n.decode_outputs(std::span<const double>(in, 2), phys));
    EXPECT_EQ(phys[0], in[0]);
    EXPECT_EQ(phys[1], in[1]);
  }
}

TEST(Normalization, OutputsRoundTripAndDecodeIsClampedToTheSpeedLimits) {
  Normalization n;
  ASSERT_TRUE(n.add_output({"wheel_left_rad_s", Range{-5.0, 5.0}}).ok());
  ASSERT_TRUE(n.add_output({"wheel_right_rad_s", Range{-2.0, 6.0}}).ok());
  const double phys[] = {2.5, 4.0};
  double net[2];
  ASSERT_TRUE(n.encode_outputs(phys, net));
  EXPECT_EQ(net[0], 0.5);
  EXPECT_EQ(net[1], 0.5);
  double back[2];
  ASSERT_TRUE(n.decode_outputs(net, back));
  EXPECT_EQ(back[0], 2.5);
  EXPECT_EQ(back[1], 4.0);
  const double wild[] = {3.0, -7.0};  // a network output beyond [-1, 1]
  ASSERT_TRUE(n.decode_outputs(wild, back));
  EXPECT_EQ(back[0], 5.0);
  EXPECT_EQ(back[1], -2.0);
}

TEST(Normalization, AngleRawIsDegreesOver180WithWrap) {
  Normalization n;
  ASSERT_TRUE(n.add_input({"compass_deg", Encoding::angle_raw, {}}).ok());
  auto enc = [&](double deg) {
    double net[1];
    const double in[] = {deg};
    EXPECT_TRUE(n.encode_inputs(in, net));
    return net[0];
  };
  EXPECT_EQ(enc(0.0), 0.0);
  EXPECT_EQ(enc(90.0), 0.5);
  EXPECT_EQ(enc(-90.0), -0.5);
  EXPECT_EQ(enc(-180.0), -1.0);
  EXPECT_EQ(enc(180.0), -1.0);  // wrapped to [-180, 180)
  EXPECT_EQ(enc(270.0), -0.5);
  EXPECT_EQ(enc(-450.0), -0.5);
  // The jump the sin/cos encoding exists for: 179.9 and -179.9 are 0.2 deg apart.
  EXPECT_GT(std::fabs(enc(179.9) - enc(-179.9)), 1.99);
}

TEST(Normalization, SinCosHasNoJumpAt180) {
  Normalization n;
  ASSERT_TRUE(n.add_input({"sonar_m", Encoding::linear, Range{0.0, 2.0}}).ok());
  ASSERT_TRUE(n.add_input({"compass_deg", Encoding::angle_sincos, {}}).ok());
  EXPECT_EQ(n.physical_input_dim(), 2u);
  EXPECT_EQ(n.network_input_dim(), 3u);
  auto enc = [&](double deg, double* net) {
    const double in[] = {1.0, deg};
    EXPECT_TRUE(n.encode_inputs(in, std::span<double>(net, 3)));
    EXPECT_EQ(net[0], 0.0);
  };
  double a[3], b[3], c[3], d[3];
  enc(180.0, a);
  enc(-180.0, b);
  EXPECT_EQ(a[1], b[1]);  // identical, bit for bit
  EXPECT_EQ(a[2], b[2]);
  EXPECT_NEAR(a[1], 0.0, 1e-15);
  EXPECT_EQ(a[2], -1.0);
  enc(179.9, c);
  enc(-179.9, d);
  EXPECT_LT(std::hypot(c[1] - d[1], c[2] - d[2]), 0.004);  // 0.2 deg apart on the unit circle
  enc(90.0, c);
  EXPECT_EQ(c[1], 1.0);
  EXPECT_NEAR(c[2], 0.0, 1e-15);
}

TEST(Normalization, NonFiniteValuesAreReportedAndBecomeNaN) {
  Normalization n;
  ASSERT_TRUE(n.add_input({"a", Encoding::linear, Range{0.0, 1.0}}).ok());
  ASSERT_TRUE(n.add_input({"h", Encoding::angle_sincos, {}}).ok());
  const double in[] = {0.5, std::numeric_limits<double>::quiet_NaN()};
  double net[3];
  EXPECT_FALSE(n.encode_inputs(in, net));
  EXPECT_EQ(net[0], 0.0);
  EXPECT_TRUE(std::isnan(net[1]));
  EXPECT_TRUE(std::isnan(net[2]));
  ASSERT_TRUE(n.add_output({"w", Range{-1.0, 1.0}}).ok());
  const double inf[] = {std::numeric_limits<double>::infinity()};
  double out[1];
  EXPECT_FALSE(n.decode_outputs(inf, out));
  EXPECT_TRUE(std::isnan(out[0]));
  EXPECT_FALSE(n.encode_outputs(inf, out));
}

TEST(Normalization, BadChannelsAreRejected) {
  Normalization n;
  EXPECT_FALSE(n.add_input({"", Encoding::linear, Range{0.0, 1.0}}).ok());
  EXPECT_FALSE(n.add_input({"a", Encoding::linear, Range{1.0, 1.0}}).ok());
  EXPECT_FALSE(n.add_input({"a", Encoding::linear, Range{0.0, std::numeric_limits<double>::infinity()}}).ok());
  ASSERT_TRUE(n.add_input({"a", Encoding::linear, Range{0.0, 1.0}}).ok());
  auto r = n.add_input({"a", Encoding::angle_raw, {}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("duplicate"), std::string::npos);
  EXPECT_FALSE(n.add_output({"w", Range{2.0, -2.0}}).ok());
  EXPECT_EQ(n.network_input_dim(), 1u);
}

}  // namespace
