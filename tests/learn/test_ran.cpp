// Each rule of the paper's algorithm alone (learn/README.md), the LMS step
// against a numerical gradient, and the options beside the preset.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "learn/ran.hpp"
#include "tests/learn/kernel_guard.hpp"

namespace {

using learn::Criterion;
using learn::Ran;
using learn::RanParams;
using learn::RanState;

// gamma^n as the product the README specifies.
double product_power(double gamma, int n) {
  double p = 1.0;
  for (int i = 0; i < n; ++i) p *= gamma;
  return p;
}

TEST(RanEps, DecaysAsProductOfGammaAndStopsAtFloor) {
  const Ran net(2, 2);
  EXPECT_EQ(net.distance_threshold(0), 0.5);
  EXPECT_EQ(net.distance_threshold(1), 0.5 * 0.9);
  EXPECT_EQ(net.distance_threshold(10), 0.5 * product_power(0.9, 10));
  // 0.5 * 0.9^26 = 0.0323 > 0.03, 0.5 * 0.9^27 = 0.0291 < 0.03: floor from n = 27.
  EXPECT_EQ(net.distance_threshold(26), 0.5 * product_power(0.9, 26));
  EXPECT_GT(net.distance_threshold(26), 0.03);
  EXPECT_EQ(net.distance_threshold(27), 0.03);
  EXPECT_EQ(net.distance_threshold(1000000), 0.03);
}

TEST(RanEps, LearnUsesEpsOfTheObservationIndex) {
  // A first unit gets width kd * eps(n): allocate it at observation 3.
  Ran net(1, 1);
  const double x0[] = {0.0};
  for (int n = 0; n < 3; ++n) {
    const double y[] = {0.0};
    EXPECT_FALSE(net.learn(x0, y).allocated);
  }
  const double y[] = {0.9};
  ASSERT_TRUE(net.learn(x0, y).allocated);
  EXPECT_EQ(net.widths()[0], 0.5 * (0.5 * product_power(0.9, 3)));
}

TEST(RanBias, FirstObservationSetsBiasAndAllocatesNothing) {
  Ran net(2, 2);
  const double x[] = {0.3, -0.2};
  const double y[] = {0.7, -0.4};
  const auto info = net.learn(x, y);
  EXPECT_FALSE(info.allocated);
  EXPECT_EQ(net.units(), 0u);
  EXPECT_EQ(net.observations(), 1u);
  EXPECT_EQ(net.bias()[0], 0.7);
  EXPECT_EQ(net.bias()[1], -0.4);
  double out[2];
  const double elsewhere[] = {-0.9, 0.9};
  net.predict(elsewhere, out);
  EXPECT_EQ(out[0], 0.7);
  EXPECT_EQ(out[1], -0.4);
}

TEST(RanAllocation, EveryOutputErrorLargeAndFarAllocatesWithErrorsAsWeights) {
  Ran net(2, 2);
  const double x0[] = {0.0, 0.0};
  const double y0[] = {0.1, 0.2};
  (void)net.learn(x0, y0);
  // Observation 1: eps(1) = 0.45; no unit yet so the distance is infinite.
  const double x1[] = {0.5, -0.5};
  const double y1[] = {0.6, -0.3};
  const auto info = net.learn(x1, y1);
  ASSERT_TRUE(info.allocated);
  ASSERT_EQ(net.units(), 1u);
  EXPECT_EQ(net.centres()[0], 0.5);
  EXPECT_EQ(net.centres()[1], -0.5);
  EXPECT_EQ(net.weights()[0], 0.6 - 0.1);  // e_1 = y - bias
  EXPECT_EQ(net.weights()[1], -0.3 - 0.2);
  EXPECT_EQ(net.widths()[0], 0.5 * 0.45);  // first unit: kd * eps(1)
  // The bias is untouched by an allocation.
  EXPECT_EQ(net.bias()[0], 0.1);
  EXPECT_EQ(net.bias()[1], 0.2);
}

TEST(RanAllocation, OneSmallOutputErrorMeansNoAllocationButAnLmsStep) {
  Ran net(2, 2);
  const double x0[] = {0.0, 0.0};
  const double y0[] = {0.0, 0.0};
  (void)net.learn(x0, y0);
  const double x1[] = {0.5, 0.5};
  const double y1[] = {0.8, 0.02};  // |e_2| = 0.02 <= e_min = 0.03
  const auto info = net.learn(x1, y1);
  EXPECT_FALSE(info.allocated);
  EXPECT_EQ(net.units(), 0u);
  // LMS on the bias: w_j0 += eta * e_j * 1.
  EXPECT_EQ(net.bias()[0], 0.3 * 0.8);
  EXPECT_EQ(net.bias()[1], 0.3 * 0.02);
}

TEST(RanAllocation, ErrorExactlyAtThresholdDoesNotAllocate) {
  RanParams p;
  p.e_min = 0.5;
  Ran net(1, 1, p);
  const double x[] = {0.0};
  const double y0[] = {0.0};
  (void)net.learn(x, y0);
  const double y1[] = {0.5};  // |e| == e_min: the test is strict
  EXPECT_FALSE(net.learn(x, y1).allocated);
}

TEST(RanAllocation, DistanceCriterionAndSecondWidthRule) {
  Ran net(1, 1);
  const double y0[] = {0.0};
  const double x0[] = {0.0};
  (void)net.learn(x0, y0);
  const double big[] = {0.9};
  const double xa[] = {-0.8};
  ASSERT_TRUE(net.learn(xa, big).allocated);  // n = 1
  // n = 2: eps(2) = 0.405. A point 0.3 from the unit: too close, however large the error.
  const double xb[] = {-0.5};
  const double huge[] = {-0.9};
  EXPECT_FALSE(net.learn(xb, huge).allocated);
  EXPECT_EQ(net.units(), 1u);
  // n = 3: eps(3) = 0.3645. The centre moved a little in the LMS step; a point
  // far away allocates with width kd * distance to the nearest centre.
  const double centre_before = net.centres()[0];
  const double xc[] = {0.7};
  ASSERT_TRUE(net.learn(xc, big).allocated);
  ASSERT_EQ(net.units(), 2u);
  EXPECT_EQ(net.widths()[1], 0.5 * std::sqrt((0.7 - centre_before) * (0.7 - centre_before)));
}

TEST(RanAllocation, DistanceExactlyAtEpsDoesNotAllocate) {
  RanParams p;
  p.eps_max = 0.5;
  p.eps_min = 0.5;  // eps(n) = 0.5 for every n
  Ran net(1, 1, p);
  const double x0[] = {0.0};
  const double y0[] = {0.0};
  (void)net.learn(x0, y0);
  const double y[] = {0.9};
  const double xa[] = {-0.25};
  ASSERT_TRUE(net.learn(xa, y).allocated);
  const double at_eps[] = {0.25};  // distance 0.5 == eps
  EXPECT_FALSE(net.learn(at_eps, y).allocated);
}

TEST(RanCriterion, PlattErrorNormAllocatesWhereThePaperDoesNot) {
  const double x0[] = {0.0, 0.0};
  const double y0[] = {0.0, 0.0};
  const double x1[] = {0.5, 0.5};
  const double y1[] = {0.8, 0.02};  // ||e|| = 0.80025 > 0.03, but |e_2| < 0.03
  Ran paper(2, 2, RanParams::paper());
  Ran platt(2, 2, RanParams::platt());
  EXPECT_EQ(RanParams::platt().criterion, Criterion::error_norm);
  (void)paper.learn(x0, y0);
  (void)platt.learn(x0, y0);
  EXPECT_FALSE(paper.learn(x1, y1).allocated);
  EXPECT_TRUE(platt.learn(x1, y1).allocated);
  // Both small: neither allocates.
  const double x2[] = {-0.9, -0.9};
  const double y2[] = {0.02, 0.02};  // norm 0.028 < 0.03
  EXPECT_FALSE(platt.learn(x2, y2).allocated);
}

// A network with a few units, built directly so the LMS step can be examined.
RanState sample_state() {
  RanState s;
  s.input_dim = 3;
  s.output_dim = 2;
  s.observations = 100;
  s.centres = {0.1, -0.2, 0.3, -0.4, 0.5, 0.0, 0.2, 0.2, -0.3};
  s.widths = {0.6, 0.8, 0.5};
  s.weights = {0.4, -0.3, 0.7, 0.2, -0.5, 0.6};
  s.bias = {0.05, -0.1};
  return s;
}

double half_squared_error(const RanState& s, const double* x, const double* y) {
  RanParams p;
  auto net = Ran::from_state(p, s);
  EXPECT_TRUE(net.ok());
  double out[2];
  net->predict(std::span<const double>(x, 3), out);
  return 0.5 * ((y[0] - out[0]) * (y[0] - out[0]) + (y[1] - out[1]) * (y[1] - out[1]));
}

TEST(RanLms, StepIsEtaTimesTheNegativeGradientOfHalfSquaredError) {
  // E = 1/2 sum_j e_j^2. dE/dw_jk = -e_j Phi_k, and
  // dE/du_ki = -(2/sigma_k^2)(x_i - u_ki) Phi_k sum_j w_jk e_j, so eq. (4) is
  // -eta dE/dw and eq. (3), with its 2 eta / sigma^2, is exactly -eta dE/du.
  RanParams p;
  p.e_min = 1e9;  // never allocate: always the LMS step
  const RanState s0 = sample_state();
  const double x[] = {0.0, 0.1, 0.1};
  const double y[] = {0.9, -0.6};
  auto net = Ran::from_state(p, s0);
  ASSERT_TRUE(net.ok());
  ASSERT_FALSE(net->learn(x, y).allocated);
  const RanState s1 = net->state();

  auto check = [&](std::vector<double> RanState::*field, std::size_t i) {
    const double h = 1e-6;
    RanState plus = s0;
    RanState minus = s0;
    (plus.*field)[i] += h;
    (minus.*field)[i] -= h;
    const double grad = (half_squared_error(plus, x, y) - half_squared_error(minus, x, y)) / (2 * h);
    const double step = (s1.*field)[i] - (s0.*field)[i];
    EXPECT_NEAR(step, -p.eta * grad, 1e-8) << "index " << i;
    EXPECT_GT(std::fabs(step), 1e-6) << "index " << i << ": step should not vanish here";
  };
  for (std::size_t i = 0; i < s0.weights.size(); ++i) check(&RanState::weights, i);
  for (std::size_t i = 0; i < s0.centres.size(); ++i) check(&RanState::centres, i);
  for (std::size_t i = 0; i < s0.bias.size(); ++i) check(&RanState::bias, i);
  EXPECT_EQ(s1.widths, s0.widths);  // widths are not adapted
}

TEST(RanLms, StepReducesTheErrorOnTheSameObservation) {
  RanParams p;
  p.e_min = 1e9;
  auto net = Ran::from_state(p, sample_state());
  ASSERT_TRUE(net.ok());
  const double x[] = {0.0, 0.1, 0.1};
  const double y[] = {0.9, -0.6};
  const double before = half_squared_error(net->state(), x, y);
  (void)net->learn(x, y);
  EXPECT_LT(half_squared_error(net->state(), x, y), before);
}

TEST(RanLms, UsesValuesBeforeTheStepForEveryUnit) {
  // Recompute the step by hand from the README formulas on the old values.
  RanParams p;
  p.e_min = 1e9;
  const RanState s0 = sample_state();
  auto net = Ran::from_state(p, s0);
  ASSERT_TRUE(net.ok());
  const double x[] = {0.0, 0.1, 0.1};
  const double y[] = {0.9, -0.6};
  double s[2] = {s0.bias[0], s0.bias[1]};
  double phi[3];
  for (int k = 0; k < 3; ++k) {
    double d2 = 0;
    for (int i = 0; i < 3; ++i) {
      const double diff = x[i] - s0.centres[k * 3 + i];
      d2 += diff * diff;
    }
    phi[k] = std::exp(-(d2 * (1.0 / (s0.widths[k] * s0.widths[k]))));
    for (int j = 0; j < 2; ++j) s[j] += s0.weights[k * 2 + j] * phi[k];
  }
  const double e[2] = {y[0] - s[0], y[1] - s[1]};
  (void)net->learn(x, y);
  const RanState s1 = net->state();
  for (int k = 0; k < 3; ++k) {
    double g = 0;
    for (int j = 0; j < 2; ++j) g += s0.weights[k * 2 + j] * e[j];
    const double coef = 2.0 * 0.3 * (1.0 / (s0.widths[k] * s0.widths[k])) * phi[k] * g;
    for (int i = 0; i < 3; ++i) {
      const double u = s0.centres[k * 3 + i];
      EXPECT_EQ(s1.centres[k * 3 + i], u + coef * (x[i] - u));
    }
    for (int j = 0; j < 2; ++j) EXPECT_EQ(s1.weights[k * 2 + j], s0.weights[k * 2 + j] + (0.3 * e[j]) * phi[k]);
  }
  for (int j = 0; j < 2; ++j) EXPECT_EQ(s1.bias[j], s0.bias[j] + 0.3 * e[j]);
}

TEST(RanPrune, RemovesAUnitUselessForMObservationsAndKeepsUsefulOnes) {
  RanParams p;
  p.e_min = 1e9;  // no allocation: only LMS steps and pruning
  p.prune = true;
  p.prune_threshold = 0.01;
  p.prune_window = 5;
  RanState s;
  s.input_dim = 1;
  s.output_dim = 1;
  s.observations = 10;
  s.centres = {0.0, 0.9, -0.9};  // unit 1 never sees an input near it
  s.widths = {0.5, 0.1, 0.5};
  s.weights = {0.5, 0.5, 0.3};
  s.bias = {0.0};
  s.prune_counters = {0, 0, 0};
  auto net = Ran::from_state(p, s);
  ASSERT_TRUE(net.ok());
  const double x[] = {-0.2};  // Phi_1 = exp(-1.21/0.01): contribution ~ 0
  const double y[] = {0.3};
  for (int i = 0; i < 4; ++i) {
    const auto info = net->learn(x, y);
    EXPECT_EQ(info.pruned, 0u) << "observation " << i;
  }
  EXPECT_EQ(net->units(), 3u);
  const auto info = net->learn(x, y);  // the 5th consecutive small observation
  EXPECT_EQ(info.pruned, 1u);
  ASSERT_EQ(net->units(), 2u);
  EXPECT_EQ(net->state().prune_counters.size(), 2u);
  // The survivors are units 0 and 2, in order.
  EXPECT_NEAR(net->centres()[0], 0.0, 0.1);
  EXPECT_NEAR(net->centres()[1], -0.9, 0.1);
  for (int i = 0; i < 50; ++i) (void)net->learn(x, y);
  EXPECT_EQ(net->units(), 2u);
}

TEST(RanPrune, CounterResetsWhenAUnitBecomesUsefulAgain) {
  RanParams p;
  p.e_min = 1e9;
  p.prune = true;
  p.prune_window = 3;
  RanState s;
  s.input_dim = 1;
  s.output_dim = 1;
  s.observations = 10;
  s.centres = {-0.5, 0.5};
  s.widths = {0.2, 0.2};
  s.weights = {0.5, 0.5};
  s.bias = {0.0};
  s.prune_counters = {0, 0};
  auto net = Ran::from_state(p, s);
  ASSERT_TRUE(net.ok());
  const double left[] = {-0.5};
  const double right[] = {0.5};
  const double y[] = {0.5};
  // Alternate sides: each unit is small at most 2 observations in a row.
  for (int i = 0; i < 20; ++i) {
    (void)net->learn(left, y);
    (void)net->learn(left, y);
    (void)net->learn(right, y);
    (void)net->learn(right, y);
  }
  EXPECT_EQ(net->units(), 2u);
}

TEST(RanPrune, OffByDefault) {
  EXPECT_FALSE(RanParams::paper().prune);
  RanParams p;
  p.e_min = 1e9;
  RanState s;
  s.input_dim = 1;
  s.output_dim = 1;
  s.observations = 10;
  s.centres = {0.9};
  s.widths = {0.05};
  s.weights = {0.5};
  s.bias = {0.0};
  auto net = Ran::from_state(p, s);
  ASSERT_TRUE(net.ok());
  const double x[] = {-0.9};
  const double y[] = {0.0};
  for (int i = 0; i < 1000; ++i) (void)net->learn(x, y);
  EXPECT_EQ(net->units(), 1u);
}

double test_mse(const Ran& net) {
  double sum = 0;
  int count = 0;
  for (double x = -1.0; x <= 1.0; x += 0.01, ++count) {
    double out[1];
    const double in[] = {x};
    net.predict(in, out);
    const double e = std::sin(3.0 * x) * 0.8 - out[0];
    sum += e * e;
  }
  return sum / count;
}

TEST(RanEkf, ReducesErrorOnASimpleFunctionFasterThanLms) {
  RanParams lms_p;
  RanParams ekf_p;
  ekf_p.update = learn::Update::ekf;
  Ran lms(1, 1, lms_p);
  Ran ekf(1, 1, ekf_p);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double first_mse = 0;
  for (int i = 0; i < 600; ++i) {
    const double x[] = {u(rng)};
    const double y[] = {std::sin(3.0 * x[0]) * 0.8};
    (void)lms.learn(x, y);
    (void)ekf.learn(x, y);
    if (i == 20) first_mse = test_mse(ekf);
  }
  const double ekf_mse = test_mse(ekf);
  EXPECT_LT(ekf_mse, first_mse / 4);
  EXPECT_LT(ekf_mse, 0.01);
  EXPECT_LT(ekf_mse, test_mse(lms));
  EXPECT_EQ(ekf.state().covariance.size(),
            (1 + ekf.units() * 2) * (1 + ekf.units() * 2));
}

TEST(RanState, FromStateRejectsInconsistentState) {
  RanParams p;
  RanState s = sample_state();
  s.centres.pop_back();
  auto r = Ran::from_state(p, s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("centres"), std::string::npos);
  s = sample_state();
  s.widths[1] = 0.0;
  r = Ran::from_state(p, s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("widths[1]"), std::string::npos);
  s = sample_state();
  s.weights[2] = std::nan("");
  r = Ran::from_state(p, s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("weights[2]"), std::string::npos);
  s = sample_state();
  s.observations = 0;
  EXPECT_FALSE(Ran::from_state(p, s).ok());
}

TEST(RanParamsSet, KnownNamesAndClearErrors) {
  RanParams p;
  EXPECT_TRUE(p.set("eta", 0.1).ok());
  EXPECT_EQ(p.eta, 0.1);
  EXPECT_TRUE(p.set("criterion", std::string_view("error_norm")).ok());
  EXPECT_EQ(p.criterion, Criterion::error_norm);
  EXPECT_TRUE(p.set("prune_window", std::string_view("50")).ok());
  EXPECT_EQ(p.prune_window, 50u);
  auto r = p.set("etta", 0.1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_param");
  EXPECT_NE(r.error().message.find("etta"), std::string::npos);
  r = p.set("gamma", 1.5);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("gamma"), std::string::npos);
  EXPECT_EQ(p.gamma, 0.9);  // unchanged on error
  EXPECT_FALSE(p.set("eta", std::string_view("0.1x")).ok());
  EXPECT_FALSE(p.set("prune_window", 2.5).ok());
  EXPECT_FALSE(p.set("eta", std::nan("")).ok());
}

}  // namespace

namespace {

TEST(RanLearnWithPrediction, ReturnsWhatPredictGaveBeforeTheObservation) {
  learn::Ran a(2, 2);
  learn::Ran b(2, 2);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 300; ++i) {
    const double x[] = {u(rng), u(rng)};
    const double y[] = {std::sin(3 * x[0]) * 0.7, x[0] * x[1]};
    double before[2];
    a.predict(x, before);
    double got[2] = {9, 9};
    const auto ia = a.learn(x, y);
    const auto ib = b.learn(x, y, got);
    EXPECT_EQ(got[0], before[0]) << i;
    EXPECT_EQ(got[1], before[1]) << i;
    EXPECT_EQ(ia.allocated, ib.allocated);
  }
  EXPECT_EQ(a.state().centres, b.state().centres);
  EXPECT_EQ(a.state().weights, b.state().weights);
}

}  // namespace

namespace {

TEST(RanRobustness, NonFiniteObservationIsRejectedAndChangesNothing) {
  learn::Ran net(2, 1);
  const double x0[] = {0.0, 0.0};
  const double y0[] = {0.2};
  (void)net.learn(x0, y0);
  const double x1[] = {0.9, -0.9};
  const double y1[] = {-0.7};
  ASSERT_TRUE(net.learn(x1, y1).allocated);
  const learn::RanState before = net.state();
  const double nan_x[] = {std::nan(""), 0.5};
  const double inf_y[] = {INFINITY};
  auto info = net.learn(nan_x, y1);
  EXPECT_TRUE(info.rejected);
  EXPECT_FALSE(info.allocated);
  info = net.learn(x1, inf_y);
  EXPECT_TRUE(info.rejected);
  const learn::RanState after = net.state();
  EXPECT_EQ(after.observations, before.observations);
  EXPECT_EQ(after.centres, before.centres);
  EXPECT_EQ(after.weights, before.weights);
  EXPECT_EQ(after.bias, before.bias);
  EXPECT_FALSE(net.learn(x1, y1).rejected);
}

}  // namespace

namespace {

// The specialised loops for D = 7, 8, 9 with K = 2 must give the bits of the
// README formulas, like the generic ones (checked by hand here, per size).
// The scalar kernel's formulas (glibc exp; test_kernel.cpp checks the vectorised one).
TEST(RanLms, SpecialisedSizesFollowTheFormulasBitForBit) {
  const kernel_guard::Use scalar(learn::Kernel::scalar);
  for (std::size_t d : {std::size_t{7}, std::size_t{8}, std::size_t{9}, std::size_t{5}}) {
    std::mt19937 rng(static_cast<unsigned>(d));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const std::size_t m = 6;
    learn::RanState s0;
    s0.input_dim = d;
    s0.output_dim = 2;
    s0.observations = 50;
    for (std::size_t i = 0; i < m * d; ++i) s0.centres.push_back(u(rng) * 0.3);
    for (std::size_t i = 0; i < m; ++i) s0.widths.push_back(0.6 + 0.2 * u(rng));
    for (std::size_t i = 0; i < m * 2; ++i) s0.weights.push_back(u(rng));
    s0.bias = {0.1, -0.2};
    learn::RanParams p;
    p.e_min = 1e9;
    auto net = learn::Ran::from_state(p, s0);
    ASSERT_TRUE(net.ok());
    std::vector<double> x(d);
    for (double& v : x) v = u(rng) * 0.3;
    const double y[] = {0.5, -0.5};
    double s[2] = {s0.bias[0], s0.bias[1]};
    std::vector<double> phi(m);
    for (std::size_t k = 0; k < m; ++k) {
      double d2 = 0;
      for (std::size_t i = 0; i < d; ++i) {
        const double diff = x[i] - s0.centres[k * d + i];
        d2 += diff * diff;
      }
      phi[k] = std::exp(-(d2 * (1.0 / (s0.widths[k] * s0.widths[k]))));
      for (int j = 0; j < 2; ++j) s[j] += s0.weights[k * 2 + j] * phi[k];
    }
    double predicted[2];
    net->predict(x, predicted);
    EXPECT_EQ(predicted[0], s[0]) << "D=" << d;
    EXPECT_EQ(predicted[1], s[1]) << "D=" << d;
    const double e[2] = {y[0] - s[0], y[1] - s[1]};
    (void)net->learn(x, y);
    const learn::RanState s1 = net->state();
    for (std::size_t k = 0; k < m; ++k) {
      double g = 0;
      for (int j = 0; j < 2; ++j) g += s0.weights[k * 2 + j] * e[j];
      const double coef = 2.0 * 0.3 * (1.0 / (s0.widths[k] * s0.widths[k])) * phi[k] * g;
      for (std::size_t i = 0; i < d; ++i) {
        const double c = s0.centres[k * d + i];
        EXPECT_EQ(s1.centres[k * d + i], c + coef * (x[i] - c)) << "D=" << d;
      }
      for (int j = 0; j < 2; ++j) {
        EXPECT_EQ(s1.weights[k * 2 + j], s0.weights[k * 2 + j] + (0.3 * e[j]) * phi[k]) << "D=" << d;
      }
    }
  }
}

}  // namespace
