// The teach options beside the paper (issue 11, learn/README.md "The teach
// options"): presets survive a model file bit for bit and continue exactly;
// every option is off under the paper's preset, whose numbers on a fixed
// stream are pinned against the code from before the options existed; each
// option does what it says; version-2 model files are checked field by field
// and version 1 still loads; learn::train applies a mirror map.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "learn/model.hpp"
#include "tests/learn/kernel_guard.hpp"
#include "tests/learn/paper_golden.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using learn::Model;
using learn::Normalization;
using learn::Ran;
using learn::RanParams;
using learn::RanState;
using paper_golden::kD;
using paper_golden::kK;
using paper_golden::uniform;

bool bit_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

bool bit_equal(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Every RanState field, bit for bit, and the parameters.
void expect_same_network(const Ran& a, const Ran& b) {
  const RanState sa = a.state();
  const RanState sb = b.state();
  EXPECT_EQ(a.params(), b.params());
  EXPECT_EQ(sa.input_dim, sb.input_dim);
  EXPECT_EQ(sa.output_dim, sb.output_dim);
  EXPECT_EQ(sa.observations, sb.observations);
  EXPECT_TRUE(bit_equal(sa.centres, sb.centres)) << "centres";
  EXPECT_TRUE(bit_equal(sa.widths, sb.widths)) << "widths";
  EXPECT_TRUE(bit_equal(sa.weights, sb.weights)) << "weights";
  EXPECT_TRUE(bit_equal(sa.bias, sb.bias)) << "bias";
  EXPECT_EQ(sa.prune_counters, sb.prune_counters);
  EXPECT_TRUE(bit_equal(sa.covariance, sb.covariance)) << "covariance";
  EXPECT_TRUE(bit_equal(sa.linear, sb.linear)) << "linear";
  EXPECT_EQ(sa.selected, sb.selected);
  EXPECT_TRUE(bit_equal(sa.last_selected, sb.last_selected)) << "last_selected";
  EXPECT_TRUE(bit_equal(sa.input_mean, sb.input_mean)) << "input_mean";
  EXPECT_TRUE(bit_equal(sa.input_m2, sb.input_m2)) << "input_m2";
  EXPECT_TRUE(bit_equal(sa.samples, sb.samples)) << "samples";
  EXPECT_EQ(a.kept_samples(), b.kept_samples());
  EXPECT_EQ(a.selected(), b.selected());
}

Model make_model(const RanParams& p, learn::Mirror mirror = {}, std::size_t d = kD, std::size_t k = kK) {
  return Model{Ran(d, k, p), Normalization::identity(d, k), nlohmann::json::object(), std::move(mirror)};
}

learn::Mirror reversal_mirror() { return learn::Mirror{{6, 5, 4, 3, 2, 1, 0}, {1, 0}, {}}; }
// Six sonars reversed and a raw compass angle (input 6) that changes sign:
// obms's mirror for a six-sonar ring with inputs = "sonar+compass".
learn::Mirror compass_mirror() { return learn::Mirror{{5, 4, 3, 2, 1, 0, 6}, {1, 0}, {6}}; }

// Rows [from, to) of a paper_golden::stream through learn::train.
void train_rows(Model& m, const std::vector<double>& rows, std::size_t from, std::size_t to) {
  constexpr std::size_t w = kD + kK;
  for (std::size_t r = from; r < to; ++r) {
    (void)learn::train(m, std::span<const double>(rows.data() + r * w, kD),
                       std::span<const double>(rows.data() + r * w + kD, kK));
  }
}

class TeachFiles : public ::testing::Test {
 protected:
  const obms_test::TempDir tmp_{"obms-teach-test"};
  const fs::path dir_ = tmp_.dir();
};

// ---- 1. Presets round-trip through a model file and continue exactly ----

struct PresetCase {
  const char* name;
  RanParams params;
  learn::Mirror mirror;
};

std::vector<PresetCase> preset_cases() {
  RanParams std_metric = RanParams::teach();
  std_metric.metric = learn::Metric::input_std;
  RanParams small_ring = RanParams::teach();
  small_ring.keep_samples = 90;  // the ring wraps before the save: its head is not slot 0
  return {{"paper", RanParams::paper(), {}},
          {"teach", RanParams::teach(), {}},
          {"teach_input_std", std_metric, {}},
          {"teach_mirror", RanParams::teach(), reversal_mirror()},
          {"teach_mirror_compass", RanParams::teach(), compass_mirror()},
          {"teach_small_ring", small_ring, {}}};
}

using PresetRoundTrip = TeachFiles;

TEST_F(PresetRoundTrip, SaveLoadIsBitExactAndContinuesAsUninterruptedTraining) {
  const std::vector<double> rows = paper_golden::stream(300, 7u);
  for (const PresetCase& c : preset_cases()) {
    SCOPED_TRACE(c.name);
    const bool keeps = c.params.keep_samples > 0;
    Model m = make_model(c.params, c.mirror);
    train_rows(m, rows, 0, 150);
    if (keeps) {
      auto info = m.network.consolidate();
      ASSERT_TRUE(info.ok()) << info.error().message;
    }
    train_rows(m, rows, 150, 200);  // some LMS after the refit
    // The state must hold what the test is about.
    const RanState s = m.network.state();
    ASSERT_GT(m.network.units(), 3u);
    if (c.params.select_distance > 0) {
      EXPECT_LT(s.selected, s.observations) << "the dwell rows should have been skipped";
      EXPECT_EQ(s.last_selected.size(), kD);
    } else if (c.params.select_distance == 0) {
      EXPECT_EQ(s.selected, s.observations);
    }
    if (keeps) {
      EXPECT_GT(m.network.kept_samples(), 0u);
    }
    if (c.params.keep_samples == 90) {
      EXPECT_EQ(m.network.kept_samples(), 90u);
    }
    EXPECT_EQ(s.linear.size(), c.params.linear ? kK * kD : 0u);
    EXPECT_EQ(s.input_mean.size(), c.params.metric == learn::Metric::input_std ? kD : 0u);
    if (c.mirror.enabled()) {
      // Each selected row is learned twice (its mirrored copy is selected with it).
      EXPECT_EQ(s.selected % 2, 0u);
      EXPECT_EQ(s.observations, 200u + s.selected / 2);
    }

    const fs::path file = dir_ / (std::string(c.name) + ".json");
    ASSERT_TRUE(learn::save_model(m, file).ok());
    auto back = learn::load_model(file);
    ASSERT_TRUE(back.ok()) << back.error().message;
    expect_same_network(back->network, m.network);
    EXPECT_EQ(back->mirror, m.mirror);
    EXPECT_EQ(back->normalization, m.normalization);

    // Continue both: the loaded one must be the uninterrupted one, bit for bit.
    Model& loaded = *back;
    train_rows(m, rows, 200, 300);
    train_rows(loaded, rows, 200, 300);
    if (keeps) {
      auto a = m.network.consolidate();
      auto b = loaded.network.consolidate();
      ASSERT_TRUE(a.ok() && b.ok());
      EXPECT_EQ(a->samples, b->samples);
      EXPECT_EQ(a->rmse_before, b->rmse_before);
      EXPECT_EQ(a->rmse_after, b->rmse_after);
    }
    expect_same_network(loaded.network, m.network);
    std::mt19937 g(99);
    for (int i = 0; i < 20; ++i) {
      double x[kD];
      for (double& v : x) v = uniform(g);
      double ya[kK], yb[kK];
      m.network.predict(x, ya);
      loaded.network.predict(x, yb);
      EXPECT_EQ(std::memcmp(ya, yb, sizeof ya), 0);
    }
  }
}

// ---- 3. Every new option is off under the paper's preset ----

TEST(PaperUnchanged, PaperPresetIsTheDefaultWithEveryTeachOptionOff) {
  const RanParams p = RanParams::paper();
  EXPECT_EQ(p, RanParams{});
  EXPECT_EQ(p.allocation, learn::Allocation::error_and_distance);
  EXPECT_EQ(p.width_rule, learn::WidthRule::nearest);
  EXPECT_EQ(p.metric, learn::Metric::normalised);
  EXPECT_TRUE(p.adapt_centres);
  EXPECT_FALSE(p.linear);
  EXPECT_EQ(p.select_distance, 0.0);
  EXPECT_EQ(p.select_error, 0.0);
  EXPECT_EQ(p.keep_samples, 0u);
  EXPECT_FALSE(p.refit_width);
  EXPECT_EQ(p.update, learn::Update::lms);
  EXPECT_FALSE(p.prune);
  // The paper's own numbers (section 4).
  EXPECT_EQ(p.eps_max, 0.5);
  EXPECT_EQ(p.eps_min, 0.03);
  EXPECT_EQ(p.gamma, 0.9);
  EXPECT_EQ(p.eta, 0.3);
  EXPECT_EQ(p.kd, 0.5);
  EXPECT_EQ(p.e_min, 0.03);
  EXPECT_EQ(p.criterion, learn::Criterion::every_output);
  // Platt differs in the criterion only.
  RanParams platt = RanParams::platt();
  EXPECT_EQ(platt.criterion, learn::Criterion::error_norm);
  platt.criterion = learn::Criterion::every_output;
  EXPECT_EQ(platt, p);
  // Presets by name.
  EXPECT_EQ(*RanParams::preset("paper"), RanParams::paper());
  EXPECT_EQ(*RanParams::preset("platt"), RanParams::platt());
  EXPECT_EQ(*RanParams::preset("teach"), RanParams::teach());
  auto unknown = RanParams::preset("fast");
  ASSERT_FALSE(unknown.ok());
  EXPECT_EQ(unknown.error().code, "bad_param");
}

TEST(PaperUnchanged, PaperNetworkKeepsNoTeachState) {
  Ran net(kD, kK);
  const std::vector<double> rows = paper_golden::stream(200, 3u);
  for (std::size_t r = 0; r < 200; ++r) {
    const auto info = net.learn(std::span<const double>(rows.data() + r * 9, kD),
                                std::span<const double>(rows.data() + r * 9 + kD, kK));
    EXPECT_TRUE(info.selected);
  }
  const RanState s = net.state();
  EXPECT_TRUE(s.linear.empty());
  EXPECT_TRUE(s.last_selected.empty());
  EXPECT_TRUE(s.input_mean.empty());
  EXPECT_TRUE(s.input_m2.empty());
  EXPECT_TRUE(s.samples.empty());
  EXPECT_EQ(s.selected, s.observations);
  EXPECT_EQ(net.kept_samples(), 0u);
  double scale[kD];
  net.input_scale(scale);
  for (double v : scale) EXPECT_EQ(v, 1.0);
  auto c = net.consolidate();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, "no_samples");
}

// The golden numbers below were printed by a throwaway program built against
// learn/ at a7d30fb, the commit before the teach options (9e951b9), i.e. the
// worktree /work/wt-worldgen:
//
//   #include <cinttypes>
//   #include <cstdio>
//   #include "tests/learn/paper_golden.hpp"
//   int main() {
//     for (const auto& v : paper_golden::variants()) {
//       const auto d = paper_golden::run(v.params, v.count, v.seed);
//       std::printf("%s: units=%" PRIu64 " observations=%" PRIu64 " allocations=%" PRIu64
//                   " parameters=0x%016" PRIx64 " online=0x%016" PRIx64 " probe=0x%016" PRIx64
//                   " bias0=%a bias1=%a weight0=%a centre0=%a width0=%a probe0=%a\n", v.name, d.units,
//                   d.observations, d.allocations, d.parameters, d.online, d.probe, d.bias0, d.bias1,
//                   d.weight0, d.centre0, d.width0, d.probe0);
//     }
//   }
//
//   g++ -std=c++20 -ffp-contract=off -O2 -I/work/wt-worldgen -I<a dir holding tests/learn/paper_golden.hpp>
//       -I/usr/include/eigen3 print_golden.cpp /work/wt-worldgen/learn/ran.cpp
//       /work/wt-worldgen/learn/normalization.cpp
//
// (g++ 12.2, x86-64). The same program built against learn/ after the teach
// options printed identical lines.
struct Golden {
  const char* name;
  std::uint64_t units, observations, allocations, parameters, online, probe;
  double bias0, bias1, weight0, centre0, width0, probe0;
};

constexpr Golden kGolden[] = {
    {"paper", 344, 600, 344, 0x4a32387156638d6aULL, 0x065092424bdcd800ULL, 0xf3d0314347179812ULL,
     0x1.af65357208bb3p-4, -0x1.295b89bfeac3ep-5, -0x1.b34634030ff88p-1, 0x1.c468f67fffffep-1,
     0x1.9eb851eb851ecp-3, 0x1.3e142afe7d33p-4},
    {"platt", 429, 600, 429, 0x0cbd839b801fd573ULL, 0xf7a221df93b5178eULL, 0x745c846c956802daULL,
     -0x1.517131b4a1873p-8, -0x1.1410d9363a142p-2, 0x1.b458f2884bcb5p-3, -0x1.f11342cfb627cp-1,
     0x1.ccccccccccccdp-3, 0x1.a67a3f03a61fp-7},
    {"paper_prune", 56, 600, 363, 0x56265252fdc666d9ULL, 0x3116cde8d34474caULL, 0x22d05b5322516aeeULL,
     0x1.1c9ac928796cap-2, 0x1.a993416faf038p-4, -0x1.102255adf83fbp-2, 0x1.d733ae0774468p-3,
     0x1.0619a4e4bc182p+0, 0x1.2baec78ba24f4p-2},
    {"paper_ekf", 69, 120, 69, 0xed4206acdba99ef7ULL, 0xff74a3de215da79aULL, 0x242fb26e88a4aa06ULL,
     0x1.4c8fcfdfdc9a4p-8, 0x1.292ff53a0b839p-3, -0x1.ed8b372a2b4aep-5, -0x1.85a92b2003e1cp-2,
     0x1.ccccccccccccdp-3, 0x1.a281730943362p-6},
};

// The specification's arithmetic: the scalar kernel (glibc exp). The
// vectorised kernel's distance from these runs is test_kernel.cpp's.
TEST(PaperUnchanged, NumbersOnAFixedStreamEqualTheCodeBeforeTheTeachOptions) {
  const kernel_guard::Use scalar(learn::Kernel::scalar);
  const auto variants = paper_golden::variants();
  ASSERT_EQ(variants.size(), std::size(kGolden));
  for (std::size_t i = 0; i < variants.size(); ++i) {
    const auto& v = variants[i];
    const Golden& g = kGolden[i];
    SCOPED_TRACE(v.name);
    ASSERT_STREQ(v.name, g.name);
    const paper_golden::Digest d = paper_golden::run(v.params, v.count, v.seed);
    EXPECT_EQ(d.units, g.units);
    EXPECT_EQ(d.observations, g.observations);
    EXPECT_EQ(d.allocations, g.allocations);
    EXPECT_EQ(d.parameters, g.parameters);
    EXPECT_EQ(d.online, g.online);
    EXPECT_EQ(d.probe, g.probe);
    EXPECT_EQ(d.bias0, g.bias0);
    EXPECT_EQ(d.bias1, g.bias1);
    EXPECT_EQ(d.weight0, g.weight0);
    EXPECT_EQ(d.centre0, g.centre0);
    EXPECT_EQ(d.width0, g.width0);
    EXPECT_EQ(d.probe0, g.probe0);
  }
}

// ---- 4. What each option does ----

TEST(TeachOptions, DistanceAllocationAllocatesWhenFarEvenWithZeroErrorAndNeverWhenNear) {
  RanParams p;
  p.allocation = learn::Allocation::distance;
  p.eps_max = 0.5;
  p.eps_min = 0.5;  // eps(n) = 0.5 for every n
  Ran net(2, 1, p);
  RanParams paper_p = p;
  paper_p.allocation = learn::Allocation::error_and_distance;
  Ran paper(2, 1, paper_p);

  const double x0[] = {0.0, 0.0};
  const double y0[] = {0.2};
  // Observation 0: the bias takes y, so the error is 0 - and there is no unit at all.
  EXPECT_TRUE(net.learn(x0, y0).allocated);
  EXPECT_FALSE(paper.learn(x0, y0).allocated);
  ASSERT_EQ(net.units(), 1u);
  EXPECT_EQ(net.weights()[0], 0.0);

  // Far (0.8 > eps) with the target equal to the prediction: zero error, still allocates.
  const double far[] = {0.8, 0.0};
  double y_far[1];
  net.predict(far, y_far);
  double y_far_paper[1];
  paper.predict(far, y_far_paper);
  EXPECT_TRUE(net.learn(far, y_far).allocated);
  EXPECT_FALSE(paper.learn(far, y_far_paper).allocated);
  ASSERT_EQ(net.units(), 2u);
  EXPECT_EQ(net.weights()[1], 0.0);
  EXPECT_EQ(net.centres()[2], 0.8);

  // Near (0.3 < eps from the first centre) with a large error: never allocates.
  const double near[] = {0.3, 0.0};
  for (double y : {0.9, -0.9, 5.0}) {
    const double target[] = {y};
    EXPECT_FALSE(net.learn(near, target).allocated);
  }
  const double near_far_one[] = {0.8, 0.45};  // 0.45 from the second centre
  const double big[] = {-3.0};
  EXPECT_FALSE(net.learn(near_far_one, big).allocated);
  EXPECT_EQ(net.units(), 2u);
}

TEST(TeachOptions, SharedWidthGivesEveryUnitTheWidth) {
  RanParams p;
  p.width_rule = learn::WidthRule::shared;
  p.width = 0.37;
  Ran net(kD, kK, p);
  Ran paper(kD, kK);
  const std::vector<double> rows = paper_golden::stream(200, 5u);
  for (std::size_t r = 0; r < 200; ++r) {
    std::span<const double> x(rows.data() + r * 9, kD), y(rows.data() + r * 9 + kD, kK);
    (void)net.learn(x, y);
    (void)paper.learn(x, y);
  }
  ASSERT_GT(net.units(), 5u);
  for (double w : net.widths()) EXPECT_EQ(w, 0.37);
  // The paper's rule would not have given them one width.
  const auto pw = paper.widths();
  EXPECT_NE(*std::min_element(pw.begin(), pw.end()), *std::max_element(pw.begin(), pw.end()));
}

TEST(TeachOptions, FixedCentresStayWhereTheyWereAllocatedUnderLms) {
  RanParams fixed;
  fixed.adapt_centres = false;
  fixed.keep_samples = 1;  // arithmetic-neutral; puts the control below on the same (teach) path
  RanParams moving = fixed;
  moving.adapt_centres = true;
  const std::vector<double> rows = paper_golden::stream(300, 6u);
  // Trains on the stream; returns the inputs where it allocated, in order, and
  // counts the LMS steps that changed a unit weight.
  auto run = [&](Ran& net, std::size_t& lms_moves) {
    std::vector<double> allocated_at;
    lms_moves = 0;
    for (std::size_t r = 0; r < 300; ++r) {
      std::span<const double> x(rows.data() + r * 9, kD), y(rows.data() + r * 9 + kD, kK);
      const std::vector<double> before(net.weights().begin(), net.weights().end());
      const auto info = net.learn(x, y);
      if (info.allocated) {
        allocated_at.insert(allocated_at.end(), x.begin(), x.end());
      } else if (!before.empty() && !bit_equal(net.weights(), std::span<const double>(before))) {
        ++lms_moves;
      }
    }
    return allocated_at;
  };
  Ran a(kD, kK, fixed);
  std::size_t a_moves = 0;
  const std::vector<double> a_at = run(a, a_moves);
  ASSERT_GT(a.units(), 3u);
  ASSERT_GT(a_moves, 20u);  // LMS did run and did change the weights
  EXPECT_TRUE(bit_equal(a.centres(), std::span<const double>(a_at)));
  // The control (adapt_centres = true) moved its centres on the same stream.
  Ran b(kD, kK, moving);
  std::size_t b_moves = 0;
  const std::vector<double> b_at = run(b, b_moves);
  ASSERT_EQ(b.centres().size(), b_at.size());
  EXPECT_FALSE(bit_equal(b.centres(), std::span<const double>(b_at)));
}

// y = A x + c, 3 inputs, 2 outputs.
void linear_target(const double* x, double* y) {
  y[0] = 0.3 * x[0] - 0.2 * x[1] + 0.1 * x[2] + 0.05;
  y[1] = -0.25 * x[0] + 0.15 * x[2] - 0.1;
}

TEST(TeachOptions, LinearTermFitsALinearTargetAfterConsolidation) {
  RanParams p;
  p.linear = true;
  p.keep_samples = 400;
  p.ridge_lambda = 1e-10;
  p.allocation = learn::Allocation::distance;
  p.eps_max = 4.0;  // farther than any two points of [-1, 1]^3: one unit only
  p.eps_min = 4.0;
  p.width_rule = learn::WidthRule::shared;
  p.width = 1.0;
  p.eta = 0.005;  // slow enough that LMS alone is still far from the exact fit after 400 steps
  RanParams no_linear = p;
  no_linear.linear = false;
  Ran net(3, 2, p);
  Ran control(3, 2, no_linear);
  std::mt19937 g(8);
  for (int i = 0; i < 400; ++i) {
    double x[3], y[2];
    for (double& v : x) v = uniform(g);
    linear_target(x, y);
    (void)net.learn(x, y);
    (void)control.learn(x, y);
  }
  ASSERT_EQ(net.units(), 1u);
  auto c = net.consolidate();
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->samples, 400u);
  EXPECT_LT(c->rmse_after, 1e-6);
  EXPECT_GT(c->rmse_before, 1e-3);  // LMS alone had not got there
  double worst = 0.0;
  for (int i = 0; i < 100; ++i) {
    double x[3], y[2], s[2];
    for (double& v : x) v = uniform(g);
    linear_target(x, y);
    net.predict(x, s);
    worst = std::max({worst, std::fabs(s[0] - y[0]), std::fabs(s[1] - y[1])});
  }
  EXPECT_LT(worst, 1e-6);
  const RanState s = net.state();
  ASSERT_EQ(s.linear.size(), 6u);
  EXPECT_NEAR(s.linear[0], 0.3, 1e-6);
  EXPECT_NEAR(s.linear[1], -0.2, 1e-6);
  EXPECT_NEAR(s.linear[3], -0.25, 1e-6);
  // Without the linear term one Gaussian and a bias cannot do it.
  auto cc = control.consolidate();
  ASSERT_TRUE(cc.ok());
  EXPECT_GT(cc->rmse_after, 1e-3);
}

TEST(TeachOptions, SelectionGateTrainsOnceOnRepeatsAndLetsALargeErrorThrough) {
  RanParams p;
  p.select_distance = 0.02;
  p.keep_samples = 10;
  Ran net(2, 1, p);
  const double x[] = {0.25, -0.5};
  const double y[] = {0.4};
  ASSERT_TRUE(net.learn(x, y).selected);
  const RanState after_first = net.state();
  for (int i = 1; i < 50; ++i) EXPECT_FALSE(net.learn(x, y).selected);
  const double close[] = {0.25 + 0.01, -0.5 - 0.01};  // 0.014 from the last selected input
  EXPECT_FALSE(net.learn(close, y).selected);
  EXPECT_EQ(net.selected(), 1u);
  EXPECT_EQ(net.observations(), 51u);
  EXPECT_EQ(net.kept_samples(), 1u);
  const RanState s = net.state();
  EXPECT_TRUE(bit_equal(s.weights, after_first.weights));
  EXPECT_TRUE(bit_equal(s.bias, after_first.bias));
  EXPECT_TRUE(bit_equal(s.samples, after_first.samples));
  const double away[] = {0.25, -0.47};  // 0.03 > select_distance
  EXPECT_TRUE(net.learn(away, y).selected);
  EXPECT_EQ(net.selected(), 2u);

  // select_error: the same input again, but with an error above it, trains.
  RanParams pe = p;
  pe.select_error = 0.1;
  Ran gate(2, 1, pe);
  ASSERT_TRUE(gate.learn(x, y).selected);
  const double jump[] = {0.4 + 0.5};
  EXPECT_TRUE(gate.learn(x, jump).selected);
  EXPECT_EQ(gate.selected(), 2u);
  double now[1];
  gate.predict(x, now);
  const double small[] = {now[0] + 0.05};  // error 0.05 <= select_error, same input
  EXPECT_FALSE(gate.learn(x, small).selected);
  EXPECT_EQ(gate.selected(), 2u);
  EXPECT_EQ(gate.observations(), 3u);
}

TEST(TeachOptions, KeptSamplesAreARingOfTheNewestInOrder) {
  RanParams p;
  p.keep_samples = 5;
  Ran net(2, 1, p);
  auto row = [](int i) { return std::vector<double>{0.01 * i, -0.02 * i, 0.03 * i - 0.1}; };
  for (int i = 0; i < 3; ++i) {
    const auto r = row(i);
    (void)net.learn(std::span<const double>(r.data(), 2), std::span<const double>(r.data() + 2, 1));
  }
  EXPECT_EQ(net.kept_samples(), 3u);
  std::vector<double> want;
  for (int i = 0; i < 3; ++i) {
    const auto r = row(i);
    want.insert(want.end(), r.begin(), r.end());
  }
  EXPECT_TRUE(bit_equal(net.state().samples, want));
  for (int i = 3; i < 12; ++i) {
    const auto r = row(i);
    (void)net.learn(std::span<const double>(r.data(), 2), std::span<const double>(r.data() + 2, 1));
  }
  EXPECT_EQ(net.kept_samples(), 5u);
  want.clear();
  for (int i = 7; i < 12; ++i) {
    const auto r = row(i);
    want.insert(want.end(), r.begin(), r.end());
  }
  EXPECT_TRUE(bit_equal(net.state().samples, want));
  // Through from_state (as a model file loads it) the order is kept, and the
  // next sample still replaces the oldest.
  auto copy = Ran::from_state(p, net.state());
  ASSERT_TRUE(copy.ok()) << copy.error().message;
  const auto r = row(12);
  (void)net.learn(std::span<const double>(r.data(), 2), std::span<const double>(r.data() + 2, 1));
  (void)copy->learn(std::span<const double>(r.data(), 2), std::span<const double>(r.data() + 2, 1));
  want.erase(want.begin(), want.begin() + 3);
  want.insert(want.end(), r.begin(), r.end());
  EXPECT_TRUE(bit_equal(net.state().samples, want));
  EXPECT_TRUE(bit_equal(copy->state().samples, want));
}

// A smooth nonlinear 3 -> 2 function.
void bumpy_target(const double* x, double* y) {
  y[0] = 0.6 * x[0] * x[1] - 0.4 * x[2] * x[2] + 0.2;
  y[1] = 0.5 * x[0] * x[0] * x[2] - 0.3 * x[1] + 0.2 * x[1] * x[2];
}

double training_rmse(const Ran& net) {
  const RanState s = net.state();
  const std::size_t d = net.input_dim();
  const std::size_t k = net.output_dim();
  const std::size_t n = s.samples.size() / (d + k);
  double sse = 0.0;
  std::vector<double> out(k);
  for (std::size_t r = 0; r < n; ++r) {
    net.predict(std::span<const double>(s.samples.data() + r * (d + k), d), out);
    for (std::size_t j = 0; j < k; ++j) {
      const double e = s.samples[r * (d + k) + d + j] - out[j];
      sse += e * e;
    }
  }
  return std::sqrt(sse / static_cast<double>(n * k));
}

TEST(TeachOptions, ConsolidationLowersTrainingErrorKeepsCentresAndNeedsSamples) {
  const RanParams p = RanParams::teach();
  Ran net(3, 2, p);
  std::mt19937 g(4);
  for (int i = 0; i < 800; ++i) {
    double x[3], y[2];
    for (double& v : x) v = uniform(g);
    bumpy_target(x, y);
    (void)net.learn(x, y);
  }
  ASSERT_GT(net.units(), 5u);
  const std::vector<double> centres(net.centres().begin(), net.centres().end());
  const std::vector<double> widths(net.widths().begin(), net.widths().end());
  const double lms_rmse = training_rmse(net);
  auto c = net.consolidate();
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->samples, net.kept_samples());
  EXPECT_DOUBLE_EQ(c->rmse_before, lms_rmse);
  EXPECT_DOUBLE_EQ(c->rmse_after, training_rmse(net));
  EXPECT_LT(c->rmse_after, 0.7 * lms_rmse);
  EXPECT_EQ(c->width, p.width);  // shared, not refitted
  EXPECT_TRUE(bit_equal(net.centres(), std::span<const double>(centres)));
  EXPECT_TRUE(bit_equal(net.widths(), std::span<const double>(widths)));

  // No samples: keep_samples = 0 (the paper), or nothing kept yet.
  RanParams none = p;
  none.keep_samples = 0;
  Ran without(3, 2, none);
  const double x[] = {0.1, 0.2, 0.3};
  const double y[] = {0.1, -0.1};
  (void)without.learn(x, y);
  auto e1 = without.consolidate();
  ASSERT_FALSE(e1.ok());
  EXPECT_EQ(e1.error().code, "no_samples");
  Ran empty(3, 2, p);
  auto e2 = empty.consolidate();
  ASSERT_FALSE(e2.ok());
  EXPECT_EQ(e2.error().code, "no_samples");
  const double nan_x[] = {std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0};
  EXPECT_TRUE(empty.learn(nan_x, y).rejected);  // a rejected observation keeps nothing
  auto e3 = empty.consolidate();
  ASSERT_FALSE(e3.ok());
  EXPECT_EQ(e3.error().code, "no_samples");
}

TEST(TeachOptions, ConsolidationRidgeScalesWithTheSampleCountAndLeavesTheBiasFree) {
  RanParams p = RanParams::teach();
  p.allocation = learn::Allocation::distance;  // units wherever the input is new: the constant target needs none
  p.keep_samples = 600;
  p.ridge_lambda = 10.0;  // a heavy penalty, to see what it applies to
  Ran net(3, 2, p);
  std::mt19937 g(12);
  for (int i = 0; i < 300; ++i) {
    double x[3];
    for (double& v : x) v = uniform(g);
    const double y[] = {0.9, -0.6};  // constant: the bias alone fits it
    (void)net.learn(x, y);
  }
  ASSERT_GT(net.units(), 3u);
  ASSERT_TRUE(net.consolidate().ok());
  EXPECT_NEAR(net.bias()[0], 0.9, 1e-9);
  EXPECT_NEAR(net.bias()[1], -0.6, 1e-9);
  for (double w : net.weights()) EXPECT_NEAR(w, 0.0, 1e-9);

  // The same samples twice: the penalty doubles with the data, so the fit is the same.
  RanParams q = RanParams::teach();
  q.keep_samples = 600;
  q.ridge_lambda = 0.05;
  Ran once(3, 2, q);
  for (int i = 0; i < 300; ++i) {
    double x[3], y[2];
    for (double& v : x) v = uniform(g);
    bumpy_target(x, y);
    (void)once.learn(x, y);
  }
  RanState doubled = once.state();
  doubled.samples.insert(doubled.samples.end(), doubled.samples.begin(), doubled.samples.end());
  auto twice = Ran::from_state(q, doubled);
  ASSERT_TRUE(twice.ok()) << twice.error().message;
  ASSERT_TRUE(once.consolidate().ok());
  ASSERT_TRUE(twice->consolidate().ok());
  double worst = 0.0;
  for (std::size_t i = 0; i < once.weights().size(); ++i) {
    worst = std::max(worst, std::fabs(once.weights()[i] - twice->weights()[i]));
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(once.weights().size(), 0u);
}

TEST(TeachOptions, RefitWidthPicksTheCandidateWithTheLowestHoldOutError) {
  RanParams p = RanParams::teach();
  p.width = 0.25;  // deliberately narrow for a smooth target
  p.refit_width = true;
  Ran net(3, 2, p);
  std::mt19937 g(5);
  for (int i = 0; i < 500; ++i) {
    double x[3], y[2];
    for (double& v : x) v = uniform(g);
    bumpy_target(x, y);
    (void)net.learn(x, y);
  }
  ASSERT_GT(net.units(), 5u);
  const RanState before = net.state();
  auto c = net.consolidate();
  ASSERT_TRUE(c.ok()) << c.error().message;
  const double candidates[] = {0.25 * 0.6, 0.25 * 0.8, 0.25 * 1.0, 0.25 * 1.25, 0.25 * 1.6};
  EXPECT_NE(std::find(std::begin(candidates), std::end(candidates), c->width), std::end(candidates)) << c->width;
  for (double w : net.widths()) EXPECT_EQ(w, c->width);
  EXPECT_TRUE(bit_equal(net.state().centres, before.centres));

  // The same choice, made independently: fit each candidate on 4 of every 5
  // samples (from_state with those samples) and score it on the fifth.
  const std::size_t w = 5;  // 3 inputs + 2 targets
  const std::size_t n = before.samples.size() / w;
  std::vector<double> train;
  std::vector<std::size_t> val;
  for (std::size_t r = 0; r < n; ++r) {
    if (r % 5 == 4) {
      val.push_back(r);
    } else {
      train.insert(train.end(), before.samples.begin() + static_cast<std::ptrdiff_t>(r * w),
                   before.samples.begin() + static_cast<std::ptrdiff_t>((r + 1) * w));
    }
  }
  RanParams fixed_width = p;
  fixed_width.refit_width = false;
  std::vector<double> mse;
  for (double cand : candidates) {
    RanState s = before;
    std::fill(s.widths.begin(), s.widths.end(), cand);
    s.samples = train;
    auto trial = Ran::from_state(fixed_width, s);
    ASSERT_TRUE(trial.ok()) << trial.error().message;
    ASSERT_TRUE(trial->consolidate().ok());
    double sse = 0.0;
    for (std::size_t r : val) {
      double out[2];
      trial->predict(std::span<const double>(before.samples.data() + r * w, 3), out);
      for (std::size_t j = 0; j < 2; ++j) {
        const double e = before.samples[r * w + 3 + j] - out[j];
        sse += e * e;
      }
    }
    mse.push_back(sse / static_cast<double>(val.size() * 2));
  }
  const std::size_t chosen = static_cast<std::size_t>(
      std::find(std::begin(candidates), std::end(candidates), c->width) - std::begin(candidates));
  ASSERT_LT(chosen, mse.size());
  const double best = *std::min_element(mse.begin(), mse.end());
  EXPECT_LE(mse[chosen], best * (1.0 + 1e-9)) << "chose " << c->width;
  EXPECT_NE(c->width, 0.25) << "the narrow start should not have been the best";

  // Without refit_width the widths stay.
  RanParams keep = p;
  keep.refit_width = false;
  auto same = Ran::from_state(keep, before);
  ASSERT_TRUE(same.ok());
  ASSERT_TRUE(same->consolidate().ok());
  EXPECT_TRUE(bit_equal(same->state().widths, before.widths));
}

// Which observations allocated, on a 3-input stream with input 0 scaled.
std::vector<bool> allocation_pattern(const RanParams& p, double scale0) {
  Ran net(3, 1, p);
  std::mt19937 g(10);
  std::vector<bool> pattern;
  for (int i = 0; i < 500; ++i) {
    double x[3];
    for (double& v : x) v = uniform(g);
    const double y[] = {0.3 * x[0] - 0.2 * x[1] * x[2]};
    x[0] *= scale0;
    pattern.push_back(net.learn(x, y).allocated);
  }
  return pattern;
}

TEST(TeachOptions, InputStdMetricMakesAllocationInvariantToTheScaleOfAnInput) {
  RanParams p;
  p.allocation = learn::Allocation::distance;
  p.eps_max = 1.0;
  p.eps_min = 1.0;
  p.metric = learn::Metric::input_std;
  p.metric_floor = 1e-9;
  p.metric_prior_n = 0;  // the prior variance 1/3 is not scaled with the input
  // Fixed centres: the centre gradient step (x_i - u_i) / s_i^2 (README, step 4)
  // is a plain gradient and not scale-free; the allocation test is.
  p.adapt_centres = false;
  const auto a = allocation_pattern(p, 1.0);
  const auto b = allocation_pattern(p, 0.1);
  const auto units = [](const std::vector<bool>& v) { return std::count(v.begin(), v.end(), true); };
  ASSERT_GT(units(a), 5);
  EXPECT_EQ(units(a), units(b));
  EXPECT_EQ(a, b);  // the same observations allocated
  RanParams normalised = p;
  normalised.metric = learn::Metric::normalised;
  const auto c = allocation_pattern(normalised, 1.0);
  const auto d = allocation_pattern(normalised, 0.1);
  EXPECT_NE(units(c), units(d));
  EXPECT_GT(units(c), units(d));  // a squeezed input looks like a smaller space

  // The scale the metric uses follows the input's standard deviation.
  Ran net(3, 1, p);
  std::mt19937 g(10);
  for (int i = 0; i < 500; ++i) {
    double x[3];
    for (double& v : x) v = uniform(g);
    x[0] *= 0.1;
    const double y[] = {0.0};
    (void)net.learn(x, y);
  }
  double scale[3];
  net.input_scale(scale);
  EXPECT_NEAR(scale[0], 0.1 / std::sqrt(3.0), 0.006);
  EXPECT_NEAR(scale[1], 1.0 / std::sqrt(3.0), 0.06);
}

TEST(TeachOptions, ValidateRefusesCombinationsAndSetIsOrderIndependent) {
  // Every teach option, alone, is refused with EKF or pruning.
  const std::vector<std::pair<const char*, const char*>> options = {
      {"allocation", "distance"}, {"width_rule", "shared"}, {"metric", "input_std"},
      {"adapt_centres", "false"}, {"linear", "true"},       {"select_distance", "0.1"},
      {"select_error", "0.1"},    {"keep_samples", "10"}};
  for (const auto& [name, value] : options) {
    SCOPED_TRACE(name);
    RanParams p;
    ASSERT_TRUE(p.set(name, std::string_view(value)).ok());
    EXPECT_TRUE(p.validate().ok());
    RanParams ekf = p;
    ASSERT_TRUE(ekf.set("update", std::string_view("ekf")).ok());
    auto e = ekf.validate();
    ASSERT_FALSE(e.ok());
    EXPECT_EQ(e.error().code, "bad_param");
    RanParams prune = p;
    ASSERT_TRUE(prune.set("prune", std::string_view("true")).ok());
    EXPECT_FALSE(prune.validate().ok());
  }
  RanParams teach_ekf = RanParams::teach();
  teach_ekf.update = learn::Update::ekf;
  EXPECT_FALSE(teach_ekf.validate().ok());
  RanParams teach_prune = RanParams::teach();
  teach_prune.prune = true;
  EXPECT_FALSE(teach_prune.validate().ok());
  EXPECT_TRUE(RanParams::teach().validate().ok());

  // refit_width needs the shared width rule and kept samples.
  RanParams nearest = RanParams::teach();
  nearest.width_rule = learn::WidthRule::nearest;
  nearest.refit_width = true;
  auto r1 = nearest.validate();
  ASSERT_FALSE(r1.ok());
  EXPECT_NE(r1.error().message.find("refit_width"), std::string::npos);
  RanParams no_samples = RanParams::teach();
  no_samples.keep_samples = 0;
  no_samples.refit_width = true;
  EXPECT_FALSE(no_samples.validate().ok());

  // Key order: refit_width first, its companions after; validate() at the end passes.
  RanParams p;
  ASSERT_TRUE(p.set("refit_width", std::string_view("true")).ok());
  EXPECT_FALSE(p.validate().ok());
  ASSERT_TRUE(p.set("width_rule", std::string_view("shared")).ok());
  ASSERT_TRUE(p.set("keep_samples", std::string_view("100")).ok());
  EXPECT_TRUE(p.validate().ok());
  EXPECT_TRUE(p.refit_width);
  EXPECT_EQ(p.width_rule, learn::WidthRule::shared);
  EXPECT_EQ(p.keep_samples, 100u);
  // Same with numbers, and eps_min above eps_max until eps_max comes.
  RanParams q;
  ASSERT_TRUE(q.set("refit_width", 1.0).ok());
  ASSERT_TRUE(q.set("eps_min", 0.7).ok());
  ASSERT_TRUE(q.set("width_rule", 1.0).ok());
  ASSERT_TRUE(q.set("keep_samples", 100.0).ok());
  EXPECT_FALSE(q.validate().ok());
  ASSERT_TRUE(q.set("eps_max", 0.7).ok());
  EXPECT_TRUE(q.validate().ok());
  // A value's own range is still set()'s.
  EXPECT_FALSE(q.set("width", -1.0).ok());
  EXPECT_FALSE(q.set("keep_samples", 1.5).ok());
  EXPECT_FALSE(q.set("metric", std::string_view("manhattan")).ok());
}

// ---- 5. Model file errors (version 2) and version 1 ----

Model trained_teach_model(learn::Metric metric = learn::Metric::normalised) {
  RanParams p = RanParams::teach();
  p.metric = metric;
  p.keep_samples = 500;
  Model m = make_model(p, reversal_mirror());
  train_rows(m, paper_golden::stream(100, 9u), 0, 100);
  return m;
}

void expect_bad_model(const nlohmann::json& doc, std::string_view field) {
  auto m = learn::model_from_json(doc);
  ASSERT_FALSE(m.ok()) << "accepted a document with a bad " << field;
  EXPECT_EQ(m.error().code, "bad_model");
  EXPECT_NE(m.error().message.find(field), std::string::npos) << m.error().message;
}

TEST(TeachModelFile, Version2WritesEveryNewFieldAndReadsItBack) {
  const Model m = trained_teach_model(learn::Metric::input_std);
  auto doc = learn::model_to_json(m);
  ASSERT_TRUE(doc.ok());
  EXPECT_EQ((*doc)["version"], 2);
  for (const char* f : {"selected", "linear", "last_selected", "input_mean", "input_m2", "kept_samples", "samples",
                        "mirror"}) {
    EXPECT_TRUE(doc->contains(f)) << f;
  }
  EXPECT_EQ((*doc)["kept_samples"], m.network.kept_samples());
  EXPECT_EQ((*doc)["mirror"]["inputs"], nlohmann::json({6, 5, 4, 3, 2, 1, 0}));
  auto back = learn::model_from_json(*doc);
  ASSERT_TRUE(back.ok()) << back.error().message;
  expect_same_network(back->network, m.network);
  EXPECT_EQ(back->mirror, m.mirror);
}

TEST(TeachModelFile, ACompassMirrorIsWrittenAsVersion3AndReadBack) {
  Model m = make_model(RanParams::teach(), compass_mirror());
  const auto rows = paper_golden::stream(200, 23u);
  train_rows(m, rows, 0, 200);
  auto doc = learn::model_to_json(m);
  ASSERT_TRUE(doc.ok());
  // Version 3 only for the signs: a reader of version 2 refuses the file
  // instead of mirroring the heading without them.
  EXPECT_EQ((*doc)["version"], 3);
  EXPECT_EQ((*doc)["mirror"]["negate_inputs"], nlohmann::json({6}));
  auto back = learn::model_from_json(*doc);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->mirror, m.mirror);
  expect_same_network(back->network, m.network);
}

TEST(TeachModelFile, BadVersion2FieldsAreRefusedByName) {
  const Model m = trained_teach_model(learn::Metric::input_std);
  const nlohmann::json good = *learn::model_to_json(m);
  ASSERT_TRUE(learn::model_from_json(good).ok());
  ASSERT_GT(m.network.kept_samples(), 2u);

  const std::string samples = good["samples"].get<std::string>();
  nlohmann::json doc = good;
  doc["samples"] = samples.substr(0, samples.size() - 4);  // valid base64, too few bytes
  expect_bad_model(doc, "'samples'");
  doc["samples"] = samples.substr(0, samples.size() - 3);  // not base64 any more
  expect_bad_model(doc, "'samples'");
  doc = good;
  doc["kept_samples"] = good["kept_samples"].get<std::uint64_t>() + 1;  // more than the base64 holds
  expect_bad_model(doc, "'samples'");
  doc = good;
  doc["kept_samples"] = 501;  // params.keep_samples = 500
  expect_bad_model(doc, "kept_samples");
  doc = good;
  doc.erase("kept_samples");
  expect_bad_model(doc, "kept_samples");

  doc = good;
  doc["mirror"]["inputs"] = {1, 2, 0, 3, 4, 5, 6};  // a permutation, but a 3-cycle
  expect_bad_model(doc, "mirror.inputs");
  doc = good;
  doc["mirror"]["inputs"] = {6, 5, 4, 3, 2, 1, 7};  // out of range
  expect_bad_model(doc, "mirror.inputs");
  doc = good;
  doc["mirror"]["outputs"] = {0, 0};
  expect_bad_model(doc, "mirror.outputs");
  doc = good;
  doc["mirror"]["inputs"] = {2, 1, 0};  // wrong size
  expect_bad_model(doc, "mirror.inputs");
  // negate_inputs (a compass mirror) comes with version 3 ...
  doc = good;
  doc["version"] = 3;
  doc["mirror"]["negate_inputs"] = {7u};  // out of range
  expect_bad_model(doc, "mirror.negate_inputs");
  doc["mirror"]["negate_inputs"] = {2u};  // 2 <-> 4: negating it would not come back when mirrored twice
  expect_bad_model(doc, "mirror.negate_inputs");
  doc["mirror"]["inputs"] = {5u, 4u, 3u, 2u, 1u, 0u, 6u};
  doc["mirror"]["negate_inputs"] = {6u, 6u};  // not strictly increasing
  expect_bad_model(doc, "mirror.negate_inputs");
  doc["mirror"]["negate_inputs"] = "6";
  expect_bad_model(doc, "mirror.negate_inputs");
  doc["mirror"]["negate_inputs"] = {-1};
  expect_bad_model(doc, "mirror.negate_inputs");
  doc["mirror"]["negate_inputs"] = {6u};
  ASSERT_TRUE(learn::model_from_json(doc).ok());  // the compass mirror itself is fine
  // ... and a version 2 file cannot carry it.
  doc["version"] = 2;
  expect_bad_model(doc, "mirror.negate_inputs");

  doc = good;
  doc.erase("linear");  // params.linear is true
  expect_bad_model(doc, "'linear'");
  doc = good;
  doc["linear"] = good["bias"];  // 2 doubles, not K * D = 14
  expect_bad_model(doc, "'linear'");
  doc = good;
  doc.erase("input_mean");  // metric = input_std
  expect_bad_model(doc, "input_mean");
  doc = good;
  doc.erase("selected");
  expect_bad_model(doc, "selected");
  doc = good;
  doc["selected"] = good["observations"].get<std::uint64_t>() + 1;
  expect_bad_model(doc, "selected");
  doc = good;
  doc["params"].erase("keep_samples");
  expect_bad_model(doc, "params.keep_samples");
}

TEST(TeachModelFile, Version1DocumentLoadsAsThePaperModel) {
  Model m = make_model(RanParams::paper());
  train_rows(m, paper_golden::stream(200, 15u), 0, 200);
  ASSERT_GT(m.network.units(), 3u);
  nlohmann::json doc = *learn::model_to_json(m);
  doc["version"] = 1;
  for (const char* f : {"selected", "linear", "last_selected", "input_mean", "input_m2", "kept_samples", "samples",
                        "mirror"}) {
    doc.erase(f);
  }
  for (const char* f : {"allocation", "width_rule", "width", "metric", "metric_floor", "metric_prior_n",
                        "adapt_centres", "linear", "select_distance", "select_error", "keep_samples", "ridge_lambda",
                        "refit_width"}) {
    ASSERT_TRUE(doc["params"].contains(f)) << f;
    doc["params"].erase(f);
  }
  auto back = learn::model_from_string(doc.dump());
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_EQ(back->network.params(), RanParams::paper());
  expect_same_network(back->network, m.network);
  EXPECT_EQ(back->network.selected(), back->network.observations());
  EXPECT_FALSE(back->mirror.enabled());
  // ... and it continues exactly as the paper model does.
  const auto more = paper_golden::stream(50, 16u);
  train_rows(m, more, 0, 50);
  train_rows(*back, more, 0, 50);
  expect_same_network(back->network, m.network);
}

// ---- 6. learn::train with a mirror ----

TEST(TeachMirror, TrainLearnsTheObservationThenItsMirror) {
  RanParams no_gate = RanParams::teach();
  no_gate.select_distance = 0;
  for (const RanParams& p : {RanParams::paper(), no_gate, RanParams::teach()}) {
    const bool gate = p.select_distance > 0;
    SCOPED_TRACE(gate ? "teach" : p.linear ? "teach without the gate" : "paper");
    Model m = make_model(p, reversal_mirror());
    Ran by_hand(kD, kK, p);
    Model plain = make_model(p);
    Ran once(kD, kK, p);
    const auto rows = paper_golden::stream(150, 17u);
    for (std::size_t r = 0; r < 150; ++r) {
      const double* x = rows.data() + r * 9;
      const double* y = x + kD;
      double pred[kK];
      const auto info = learn::train(m, std::span<const double>(x, kD), std::span<const double>(y, kK), pred);
      double want[kK];
      const auto first =
          by_hand.learn(std::span<const double>(x, kD), std::span<const double>(y, kK), want);
      EXPECT_EQ(std::memcmp(pred, want, sizeof pred), 0);  // the prediction for x, before the step
      double mx[kD], my[kK];
      for (std::size_t i = 0; i < kD; ++i) mx[i] = x[6 - i];
      my[0] = y[1];
      my[1] = y[0];
      if (!gate) {
        (void)by_hand.learn(mx, my);  // without a gate: simply the mirrored observation next
      } else if (first.selected) {
        (void)by_hand.learn_companion(mx, my);
      }
      EXPECT_EQ(info.units, by_hand.units());
      EXPECT_EQ(info.selected, first.selected);
      (void)learn::train(plain, std::span<const double>(x, kD), std::span<const double>(y, kK));
      (void)once.learn(std::span<const double>(x, kD), std::span<const double>(y, kK));
    }
    expect_same_network(m.network, by_hand);
    expect_same_network(plain.network, once);  // no mirror: one learn() per observation
    if (!gate) {
      EXPECT_EQ(m.network.observations(), 300u);
    } else {
      // Every row, plus the mirrored copy of each selected one (selected with it).
      EXPECT_EQ(m.network.selected() % 2, 0u);
      EXPECT_EQ(m.network.observations(), 150u + m.network.selected() / 2);
      EXPECT_LT(m.network.observations(), 300u);
    }
    // A rejected observation is not mirrored either.
    const RanState before = m.network.state();
    double bad[kD] = {0, 0, 0, std::numeric_limits<double>::infinity(), 0, 0, 0};
    const double y[] = {0.0, 0.0};
    EXPECT_TRUE(learn::train(m, bad, y).rejected);
    EXPECT_EQ(m.network.observations(), before.observations);
  }
}

TEST(TeachMirror, ACompassMirrorNegatesTheHeadingOfTheMirroredCopy) {
  RanParams no_gate = RanParams::teach();
  no_gate.select_distance = 0;
  Model m = make_model(no_gate, compass_mirror());
  learn::Mirror unsigned_mirror = compass_mirror();
  unsigned_mirror.negate_inputs.clear();
  Model without_sign = make_model(no_gate, unsigned_mirror);
  Ran by_hand(kD, kK, no_gate);
  const auto rows = paper_golden::stream(120, 19u);
  for (std::size_t r = 0; r < 120; ++r) {
    const double* x = rows.data() + r * 9;
    const double* y = x + kD;
    (void)learn::train(m, std::span<const double>(x, kD), std::span<const double>(y, kK));
    (void)learn::train(without_sign, std::span<const double>(x, kD), std::span<const double>(y, kK));
    (void)by_hand.learn(std::span<const double>(x, kD), std::span<const double>(y, kK));
    double mx[kD], my[kK] = {y[1], y[0]};
    for (std::size_t i = 0; i < 6; ++i) mx[i] = x[5 - i];
    mx[6] = -x[6];  // the world reflected about its x axis: heading a reads -a
    (void)by_hand.learn(mx, my);
  }
  expect_same_network(m.network, by_hand);
  // The sign is what made the difference: without it the copies differ.
  EXPECT_FALSE(bit_equal(m.network.state().centres, without_sign.network.state().centres));
  // Mirroring twice gives the observation back, so the map is valid as stored.
  EXPECT_TRUE(learn::validate_mirror(compass_mirror(), kD, kK).ok());
  // Signs without a permutation are refused, and never saved.
  const learn::Mirror signs_only{{}, {}, {6}};
  auto e = learn::validate_mirror(signs_only, kD, kK);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.error().message.find("mirror.negate_inputs"), std::string::npos) << e.error().message;
  EXPECT_FALSE(learn::model_to_json(make_model(no_gate, signs_only)).ok());
  learn::Mirror moved = compass_mirror();
  moved.negate_inputs = {2};  // 2 <-> 3
  auto bad = learn::model_to_json(make_model(no_gate, moved));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("mirror.negate_inputs"), std::string::npos) << bad.error().message;
}

TEST(TeachMirror, TheSelectionGateStillSkipsRepeatsWithAMirror) {
  // A robot standing still: 50 identical observations of an asymmetric scene.
  const double x[kD] = {0.9, 0.6, 0.3, 0.0, -0.3, -0.6, -0.9};
  const double y[kK] = {0.1, 0.5};
  Model plain = make_model(RanParams::teach());
  Model m = make_model(RanParams::teach(), reversal_mirror());
  for (int i = 0; i < 50; ++i) {
    const auto a = learn::train(plain, x, y);
    const auto b = learn::train(m, x, y);
    EXPECT_EQ(a.selected, i == 0);
    EXPECT_EQ(b.selected, i == 0);
  }
  EXPECT_EQ(plain.network.selected(), 1u);
  EXPECT_EQ(plain.network.kept_samples(), 1u);
  // The observation and its mirror trained once each; the repeats (and their
  // mirrors) were skipped, as without the mirror.
  EXPECT_EQ(m.network.selected(), 2u);
  EXPECT_EQ(m.network.kept_samples(), 2u);
  EXPECT_EQ(m.network.observations(), 51u);  // 50 observations + 1 mirrored copy
  EXPECT_TRUE(bit_equal(m.network.state().last_selected, std::vector<double>(x, x + kD)));
  // On a dwelling stream the mirror doubles what trains, no more.
  Model dwell_plain = make_model(RanParams::teach());
  Model dwell_mirror = make_model(RanParams::teach(), reversal_mirror());
  const auto rows = paper_golden::stream(300, 18u);
  train_rows(dwell_plain, rows, 0, 300);
  train_rows(dwell_mirror, rows, 0, 300);
  ASSERT_LT(dwell_plain.network.selected(), 300u);
  EXPECT_EQ(dwell_mirror.network.selected(), 2 * dwell_plain.network.selected());
}

// A robot with the obstacle on its right (sonars 4..6 short) turns left: the
// left wheel slower than the right. `c` in [0, 1) is how close the obstacle is.
void left_turn(std::mt19937& g, double* x, double* y, double& c) {
  static constexpr double base[kD] = {0.8, 0.7, 0.5, 0.2, -0.2, -0.5, -0.6};
  c = 0.5 * (uniform(g) + 1.0);
  for (std::size_t i = 0; i < kD; ++i) {
    x[i] = base[i] - (i >= 4 ? 0.3 * c : 0.0) + 0.03 * uniform(g);
  }
  y[0] = 0.1 - 0.2 * c;
  y[1] = 0.5 + 0.2 * c;
}

TEST(TeachMirror, ALeftTurnTaughtWithTheMirrorIsDrivenAsARightTurnWhenMirrored) {
  Model m = make_model(RanParams::teach(), reversal_mirror());
  Model plain = make_model(RanParams::teach());
  std::mt19937 g(21);
  for (int i = 0; i < 400; ++i) {
    double x[kD], y[kK], c = 0;
    left_turn(g, x, y, c);
    (void)learn::train(m, x, y);
    (void)learn::train(plain, x, y);
  }
  ASSERT_TRUE(m.network.consolidate().ok());
  ASSERT_TRUE(plain.network.consolidate().ok());
  double worst = 0.0;
  double worst_plain = 0.0;
  for (int i = 0; i < 50; ++i) {
    double x[kD], y[kK], c = 0;
    left_turn(g, x, y, c);
    double s[kK];
    m.network.predict(x, s);
    EXPECT_LT(s[0], s[1]);  // left turn
    worst = std::max({worst, std::fabs(s[0] - y[0]), std::fabs(s[1] - y[1])});
    double mx[kD];
    for (std::size_t k = 0; k < kD; ++k) mx[k] = x[6 - k];
    m.network.predict(mx, s);
    EXPECT_GT(s[0], s[1]);  // the mirrored situation: a right turn
    worst = std::max({worst, std::fabs(s[0] - y[1]), std::fabs(s[1] - y[0])});
    plain.network.predict(mx, s);
    worst_plain = std::max({worst_plain, std::fabs(s[0] - y[1]), std::fabs(s[1] - y[0])});
  }
  EXPECT_LT(worst, 0.05) << worst;
  // Without the mirror the network never saw the mirrored situation.
  EXPECT_GT(worst_plain, 0.1) << worst_plain;
}

}  // namespace
