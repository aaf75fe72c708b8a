// The vectorised kernel (learn/README.md, "The vectorised kernel") against the
// scalar one: the same distances bit for bit, its exp within 2 ulp of
// glibc's, and on the held-out reference streams (paper_golden: the paper,
// Platt, pruning and EKF variants; the teach preset) the same units, with
// every parameter and prediction within 1e-12 of the scalar run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "learn/kernel.hpp"
#include "learn/model.hpp"
#include "learn/ran.hpp"
#include "tests/learn/kernel_guard.hpp"
#include "tests/learn/paper_golden.hpp"

namespace {

using kernel_guard::Use;
using learn::Kernel;

#define REQUIRE_VECTORISED()                                                          \
  if (!learn::vectorised_kernel_available()) GTEST_SKIP() << "no AVX2/FMA on this CPU"

// |a - b| in units in the last place of b.
double ulps(double a, double b) {
  if (a == b) return 0.0;
  return std::fabs(a - b) / (std::nextafter(std::fabs(b), std::numeric_limits<double>::infinity()) - std::fabs(b));
}

TEST(VectorisedKernel, SelectionFallsBackToScalarOnlyWithoutAvx2AndIsRestored) {
  const Kernel before = learn::kernel();
  {
    const Use scalar(Kernel::scalar);
    EXPECT_EQ(learn::kernel(), Kernel::scalar);
    const Use vectorised(Kernel::vectorised);
    EXPECT_EQ(learn::kernel(), learn::vectorised_kernel_available() ? Kernel::vectorised : Kernel::scalar);
  }
  EXPECT_EQ(learn::kernel(), before);
  EXPECT_EQ(learn::to_string(Kernel::scalar), "scalar");
  EXPECT_EQ(learn::to_string(Kernel::vectorised), "vectorised");
}

TEST(VectorisedKernel, ExpIsWithinTwoUlpOfGlibcFromZeroToUnderflow) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> wide(-708.0, 0.0);
  std::uniform_real_distribution<double> near(-2.0, 0.0);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double v = i % 2 == 0 ? wide(rng) : near(rng);
    worst = std::max(worst, ulps(learn::detail::kernel_exp(v), std::exp(v)));
  }
  EXPECT_LE(worst, 2.0);
  EXPECT_EQ(learn::detail::kernel_exp(0.0), 1.0);
  EXPECT_EQ(learn::detail::kernel_exp(-0.0), 1.0);
  EXPECT_EQ(learn::detail::kernel_exp(-709.0), 0.0);
  EXPECT_EQ(learn::detail::kernel_exp(-std::numeric_limits<double>::infinity()), 0.0);
}

// Every d from 1 to 9 and every m from 1 to 13 (all tails of a four-unit
// group), with and without a per-input scale: d2 is the scalar sum's bits,
// phi is kernel_exp's bits (the lanes do what kernel_exp does).
TEST(VectorisedKernel, DistancesAreTheScalarBitsAndPhiIsKernelExp) {
  REQUIRE_VECTORISED();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t d = 1; d <= 9; ++d) {
    for (std::size_t m = 1; m <= 13; ++m) {
      for (bool scaled : {false, true}) {
        std::vector<double> x(d), scale(d), c(m * d), r(m), d2(m + 1, -1.0), phi(m + 1, -1.0);
        for (double& v : x) v = u(rng);
        for (double& v : scale) v = 1.0 + u(rng) * 0.5;
        for (double& v : c) v = u(rng);
        for (double& v : r) v = 1.0 / (0.2 + 0.5 * (u(rng) + 1.0));
        learn::detail::rbf_kernel_vectorised(x.data(), scaled ? scale.data() : nullptr, d, m, c.data(), r.data(),
                                             d2.data(), phi.data());
        for (std::size_t k = 0; k < m; ++k) {
          double want = 0.0;
          for (std::size_t i = 0; i < d; ++i) {
            const double diff = scaled ? (x[i] - c[k * d + i]) * scale[i] : x[i] - c[k * d + i];
            want += diff * diff;
          }
          ASSERT_EQ(d2[k], want) << "d=" << d << " m=" << m << " unit " << k;
          ASSERT_EQ(phi[k], learn::detail::kernel_exp(-(want * r[k]))) << "d=" << d << " m=" << m << " unit " << k;
        }
        EXPECT_EQ(d2[m], -1.0) << "wrote past m";
        EXPECT_EQ(phi[m], -1.0) << "wrote past m";
      }
    }
  }
}

struct Trained {
  learn::RanState state;
  std::vector<double> predictions;  // learn()'s prediction per observation, then predict() on probes
  std::uint64_t allocations = 0;
};

Trained train(Kernel kernel, const learn::RanParams& params, std::size_t count, std::uint32_t seed) {
  const Use use(kernel);
  learn::Ran net(paper_golden::kD, paper_golden::kK, params);
  const std::vector<double> rows = paper_golden::stream(count, seed);
  Trained out;
  constexpr std::size_t w = paper_golden::kD + paper_golden::kK;
  for (std::size_t r = 0; r < count; ++r) {
    const double* row = rows.data() + r * w;
    double pred[paper_golden::kK];
    const auto info = net.learn(std::span<const double>(row, paper_golden::kD),
                                std::span<const double>(row + paper_golden::kD, paper_golden::kK), pred);
    out.allocations += info.allocated ? 1 : 0;
    out.predictions.insert(out.predictions.end(), pred, pred + paper_golden::kK);
  }
  const std::vector<double> probes = paper_golden::stream(64, seed + 1000u);
  for (std::size_t r = 0; r < 64; ++r) {
    double y[paper_golden::kK];
    net.predict(std::span<const double>(probes.data() + r * w, paper_golden::kD), y);
    out.predictions.insert(out.predictions.end(), y, y + paper_golden::kK);
  }
  out.state = net.state();
  return out;
}

void expect_close(const std::vector<double>& a, const std::vector<double>& b, const char* what, double* worst) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i], b[i], 1e-12) << what << "[" << i << "]";
    *worst = std::max(*worst, std::fabs(a[i] - b[i]));
  }
}

// The held-out reference streams of the paper-preset golden test, plus the
// teach preset (its own forward pass, scaled metric off) and the input_std
// metric (scaled kernel).
TEST(VectorisedKernel, ReferenceStreamsGiveTheSameUnitsWithin1e12OfScalar) {
  REQUIRE_VECTORISED();
  auto variants = paper_golden::variants();
  variants.push_back({"teach", learn::RanParams::teach(), 600, 15u});
  learn::RanParams teach_std = learn::RanParams::teach();
  teach_std.metric = learn::Metric::input_std;
  variants.push_back({"teach_input_std", teach_std, 600, 16u});
  for (const auto& v : variants) {
    SCOPED_TRACE(v.name);
    const Trained s = train(Kernel::scalar, v.params, v.count, v.seed);
    const Trained x = train(Kernel::vectorised, v.params, v.count, v.seed);
    EXPECT_EQ(x.allocations, s.allocations);
    EXPECT_EQ(x.state.widths.size(), s.state.widths.size());
    EXPECT_EQ(x.state.observations, s.state.observations);
    double worst = 0.0;
    // A width is kd * the nearest distance at allocation: the same formula,
    // but the centres it measures have moved by slightly different LMS steps.
    expect_close(x.state.widths, s.state.widths, "widths", &worst);
    expect_close(x.state.centres, s.state.centres, "centres", &worst);
    expect_close(x.state.weights, s.state.weights, "weights", &worst);
    expect_close(x.state.bias, s.state.bias, "bias", &worst);
    expect_close(x.state.linear, s.state.linear, "linear", &worst);
    expect_close(x.predictions, s.predictions, "predictions", &worst);
    std::printf("%s: %zu units, largest |vectorised - scalar| %.3g\n", v.name, x.state.widths.size(), worst);
  }
}

// The vectorised path's LMS step: given its own Phi (kernel_exp), the centre
// and weight updates are the README's formulas bit for bit, for the
// specialised and generic sizes.
TEST(VectorisedKernel, LmsStepFollowsTheFormulasBitForBitGivenItsPhi) {
  REQUIRE_VECTORISED();
  const Use vectorised(Kernel::vectorised);
  for (std::size_t d : {std::size_t{8}, std::size_t{7}, std::size_t{5}}) {
    std::mt19937 rng(static_cast<unsigned>(d));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const std::size_t m = 7;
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
    std::vector<double> phi(m);
    for (std::size_t k = 0; k < m; ++k) {
      double d2 = 0;
      for (std::size_t i = 0; i < d; ++i) {
        const double diff = x[i] - s0.centres[k * d + i];
        d2 += diff * diff;
      }
      phi[k] = learn::detail::kernel_exp(-(d2 * (1.0 / (s0.widths[k] * s0.widths[k]))));
    }
    double predicted[2];
    net->predict(x, predicted);
    const double e[2] = {y[0] - predicted[0], y[1] - predicted[1]};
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


// The fused LMS step (learn/README.md "The fused LMS step"): with the
// vectorised kernel the LMS step of an observation is written into the
// centres and weights by the next forward pass. Net `at_once` reads its
// centres after every learn(), which applies each step right away (the LMS
// pass, then a plain forward pass); net `fused` is only taught. Both must
// give the same predictions and end in the same network, bit for bit, for
// the register path (D = 8) and the generic one, for every tail of a
// four-unit group and across 64-unit chunks and 256-unit blocks, and every
// reader (centres, weights, state, predict, the model text) must see the
// step.
learn::RanState random_state(std::size_t d, std::size_t m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  learn::RanState s;
  s.input_dim = d;
  s.output_dim = 2;
  s.observations = 1000;
  for (std::size_t i = 0; i < m * d; ++i) s.centres.push_back(u(rng));
  for (std::size_t i = 0; i < m; ++i) s.widths.push_back(0.5 + 0.3 * u(rng));
  for (std::size_t i = 0; i < m * 2; ++i) s.weights.push_back(0.5 * u(rng));
  s.bias = {0.1, -0.1};
  return s;
}

bool same_bits(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

void expect_same_network(const learn::Ran& a, const learn::Ran& b, const std::string& what) {
  EXPECT_TRUE(same_bits(a.centres(), b.centres())) << what << ": centres";
  EXPECT_TRUE(same_bits(a.weights(), b.weights())) << what << ": weights";
  EXPECT_TRUE(same_bits(a.bias(), b.bias())) << what << ": bias";
  EXPECT_TRUE(same_bits(a.widths(), b.widths())) << what << ": widths";
  EXPECT_EQ(a.observations(), b.observations()) << what;
}

TEST(FusedLmsStep, IsTheBitsOfTheStepAppliedAtOnceForEveryShape) {
  REQUIRE_VECTORISED();
  const Use vectorised(Kernel::vectorised);
  learn::RanParams p;
  p.e_min = 1e9;  // never allocate: every observation is an LMS step
  for (std::size_t d : {std::size_t{8}, std::size_t{7}, std::size_t{5}, std::size_t{9}}) {
    for (std::size_t m : {1, 2, 3, 4, 5, 7, 63, 64, 65, 67, 255, 256, 257, 300, 1000}) {
      const std::string what = "D=" + std::to_string(d) + " m=" + std::to_string(m);
      std::mt19937 rng(static_cast<unsigned>(d * 1000 + m));
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      auto at_once = learn::Ran::from_state(p, random_state(d, m, rng));
      ASSERT_TRUE(at_once.ok());
      learn::Ran fused = *at_once;
      std::vector<double> x(d);
      for (int step = 0; step < 12; ++step) {
        for (double& v : x) v = u(rng);
        const double y[2] = {0.6 * u(rng), 0.6 * u(rng)};
        double pa[2];
        double pf[2];
        (void)at_once->learn(x, y, pa);
        (void)at_once->centres();  // applies the step now
        (void)fused.learn(x, y, pf);
        ASSERT_TRUE(same_bits(pa, pf)) << what << " step " << step << ": prediction";
      }
      // predict() consumes the pending step in its own pass (no Phi kept).
      double ya[2];
      double yf[2];
      for (double& v : x) v = u(rng);
      at_once->predict(x, ya);
      fused.predict(x, yf);
      EXPECT_TRUE(same_bits(ya, yf)) << what << ": predict";
      // Each reader sees the step: a copy made while a step is pending, read
      // through state(), centres(), weights() and the model text.
      const double y[2] = {0.3, -0.3};
      (void)at_once->learn(x, y);
      (void)at_once->centres();
      (void)fused.learn(x, y);
      const learn::Ran copy = fused;
      const learn::RanState sa = at_once->state();
      const learn::RanState sc = copy.state();
      EXPECT_TRUE(same_bits(sa.centres, sc.centres)) << what << ": state().centres of a copy";
      EXPECT_TRUE(same_bits(sa.weights, sc.weights)) << what << ": state().weights of a copy";
      const auto text_a = learn::model_to_string(learn::Model{*at_once, learn::Normalization::identity(d, 2), {}, {}});
      const auto text_f = learn::model_to_string(learn::Model{fused, learn::Normalization::identity(d, 2), {}, {}});
      ASSERT_TRUE(text_a.ok() && text_f.ok());
      EXPECT_EQ(*text_a, *text_f) << what << ": model text";
      expect_same_network(*at_once, fused, what);
    }
  }
}

// The held-out reference streams (allocation and, with pruning, removal of
// units between steps) and a switch of kernel while a step is pending: the
// same network bit for bit as applying every step at once.
TEST(FusedLmsStep, ReferenceStreamsAndKernelSwitchesGiveTheSameBits) {
  REQUIRE_VECTORISED();
  for (const auto& v : paper_golden::variants()) {
    SCOPED_TRACE(v.name);
    const std::vector<double> rows = paper_golden::stream(v.count, v.seed);
    constexpr std::size_t w = paper_golden::kD + paper_golden::kK;
    learn::Ran at_once(paper_golden::kD, paper_golden::kK, v.params);
    learn::Ran fused(paper_golden::kD, paper_golden::kK, v.params);
    for (std::size_t r = 0; r < v.count; ++r) {
      // Every 50th observation runs the scalar kernel (a pending step is
      // then applied by the LMS pass before its forward pass).
      const Use use(r % 50 == 49 ? Kernel::scalar : Kernel::vectorised);
      const std::span<const double> x(rows.data() + r * w, paper_golden::kD);
      const std::span<const double> y(rows.data() + r * w + paper_golden::kD, paper_golden::kK);
      double pa[paper_golden::kK];
      double pf[paper_golden::kK];
      const auto ia = at_once.learn(x, y, pa);
      (void)at_once.weights();
      const auto ib = fused.learn(x, y, pf);
      ASSERT_EQ(ia.allocated, ib.allocated) << "observation " << r;
      ASSERT_EQ(ia.pruned, ib.pruned) << "observation " << r;
      ASSERT_TRUE(same_bits(pa, pf)) << "observation " << r;
    }
    expect_same_network(at_once, fused, v.name);
    EXPECT_TRUE(same_bits(at_once.state().covariance, fused.state().covariance));
  }
}

}  // namespace
