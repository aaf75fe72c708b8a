// Cost of the RAN network per call at D = 8 inputs, K = 2 outputs, each with
// the scalar kernel (path 0, glibc exp, the specification's bits) and the
// vectorised one (path 1, AVX2; learn/README.md "The vectorised kernel"):
//   BM_Kernel/m/path  the irreducible work: m squared distances and m exponentials
//                 (path 0: the plain scalar loop; path 1: learn's vectorised kernel)
//   BM_Predict/m/path  Ran::predict
//   BM_Step/m/path     one step without allocation: Ran::learn(x, y, prediction), the
//                 forward pass (whose s_j is the prediction) and one LMS step
//   BM_PredictThenLearn/m/path  the same as two calls, predict() then learn()
//   BM_StepPrune/m/path the step with the pruning bookkeeping
//   BM_EkfStep/m/path  Ran::learn with the EKF update
// After the runs a table gives, per m, each path's kernel, predict and step
// and step/kernel, and the heap allocations per call counted with a global
// operator new. Without AVX2 path 1 is skipped (an error line says so).
//   build-*/bin/bench_learn [--benchmark_min_time=0.2] [--benchmark_repetitions=5]
// (with repetitions the table uses the medians).
#include <benchmark/benchmark.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "learn/kernel.hpp"
#include "learn/ran.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
// GCC 12 sees malloc behind our operator new and warns on free() here; the
// pairing is correct because both replacements are ours.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace {

constexpr std::size_t kD = 8;
constexpr std::size_t kK = 2;
constexpr std::size_t kInputs = 1024;  // inputs cycled through, so branches and caches see variety

// Selects the kernel of path state.range(1); false (and the run skipped) when
// this CPU has no vectorised kernel.
bool select_path(benchmark::State& state) {
  const auto want = state.range(1) == 0 ? learn::Kernel::scalar : learn::Kernel::vectorised;
  if (learn::set_kernel(want) != want) {
    state.SkipWithError("no AVX2/FMA on this CPU: no vectorised kernel");
    return false;
  }
  return true;
}

std::vector<double> random_inputs(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> v(kInputs * kD);
  for (double& x : v) x = u(rng);
  return v;
}

// A network of m units spread over [-1, 1]^8 with widths like those training
// produces (kd * distance to the nearest centre), built directly.
learn::Ran make_network(std::size_t m, learn::RanParams params) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> w(0.3, 0.8);
  learn::RanState s;
  s.input_dim = kD;
  s.output_dim = kK;
  s.observations = 100000;
  s.centres.resize(m * kD);
  for (double& c : s.centres) c = u(rng);
  s.widths.resize(m);
  for (double& x : s.widths) x = w(rng);
  s.weights.resize(m * kK);
  for (double& x : s.weights) x = 0.5 * u(rng);
  s.bias = {0.1, -0.1};
  if (params.prune) s.prune_counters.assign(m, 0);
  if (params.update == learn::Update::ekf) {
    const std::size_t p = kK + m * (kK + kD);
    s.covariance.assign(p * p, 0.0);
    for (std::size_t i = 0; i < p; ++i) s.covariance[i * p + i] = params.ekf_p0;
  }
  auto net = learn::Ran::from_state(params, std::move(s));
  if (!net.ok()) {
    std::fprintf(stderr, "bench_learn: %s\n", net.error().message.c_str());
    std::exit(1);
  }
  return std::move(net).value();
}

void BM_Kernel(benchmark::State& state) {
  if (!select_path(state)) return;
  const auto m = static_cast<std::size_t>(state.range(0));
  const learn::Ran net = make_network(m, learn::RanParams::paper());
  const double* centres = net.centres().data();
  std::vector<double> inv_w2(m);
  for (std::size_t u = 0; u < m; ++u) inv_w2[u] = 1.0 / (net.widths()[u] * net.widths()[u]);
  std::mt19937 rng(1);
  const auto xs = random_inputs(rng);
  std::size_t next = 0;
  if (state.range(1) == 1) {
    std::vector<double> d2(m);
    std::vector<double> phi(m);
    for (auto _ : state) {
      const double* x = xs.data() + (next++ % kInputs) * kD;
      learn::detail::rbf_kernel_vectorised(x, nullptr, kD, m, centres, inv_w2.data(), d2.data(), phi.data());
      benchmark::DoNotOptimize(phi.data());
      benchmark::ClobberMemory();
    }
    return;
  }
  for (auto _ : state) {
    const double* x = xs.data() + (next++ % kInputs) * kD;
    double acc = 0.0;
    const double* c = centres;
    for (std::size_t u = 0; u < m; ++u, c += kD) {
      double d2 = 0.0;
      for (std::size_t i = 0; i < kD; ++i) {
        const double diff = x[i] - c[i];
        d2 += diff * diff;
      }
      acc += std::exp(-(d2 * inv_w2[u]));
    }
    benchmark::DoNotOptimize(acc);
  }
}

void BM_Predict(benchmark::State& state) {
  if (!select_path(state)) return;
  const auto m = static_cast<std::size_t>(state.range(0));
  const learn::Ran net = make_network(m, learn::RanParams::paper());
  std::mt19937 rng(1);
  const auto xs = random_inputs(rng);
  double y[kK];
  std::size_t next = 0;
  const long before = g_allocations.load();
  for (auto _ : state) {
    net.predict(std::span<const double>(xs.data() + (next++ % kInputs) * kD, kD), y);
    benchmark::DoNotOptimize(y);
  }
  state.counters["allocs_per_call"] =
      static_cast<double>(g_allocations.load() - before) / static_cast<double>(state.iterations());
}

void step_bench(benchmark::State& state, learn::RanParams params, bool separate_predict = false) {
  if (!select_path(state)) return;
  const auto m = static_cast<std::size_t>(state.range(0));
  params.e_min = 1e9;  // steady state: never allocate, always update
  learn::Ran net = make_network(m, params);
  std::mt19937 rng(1);
  const auto xs = random_inputs(rng);
  std::vector<double> ys(kInputs * kK);
  for (std::size_t i = 0; i < kInputs; ++i) {
    ys[i * kK] = std::sin(xs[i * kD] + xs[i * kD + 1]) * 0.5;
    ys[i * kK + 1] = std::cos(xs[i * kD + 2]) * 0.5;
  }
  std::size_t next = 0;
  std::size_t allocated = 0;
  double prediction[kK];
  const long before = g_allocations.load();
  for (auto _ : state) {
    const std::size_t i = next++ % kInputs;
    const std::span<const double> x(xs.data() + i * kD, kD);
    const std::span<const double> y(ys.data() + i * kK, kK);
    if (separate_predict) net.predict(x, prediction);
    // One step = predict + learn: learn() hands back the prediction of its forward pass.
    const auto info = separate_predict ? net.learn(x, y) : net.learn(x, y, prediction);
    benchmark::DoNotOptimize(prediction);
    allocated += info.allocated ? 1 : 0;
  }
  state.counters["allocs_per_call"] =
      static_cast<double>(g_allocations.load() - before) / static_cast<double>(state.iterations());
  state.counters["units"] = static_cast<double>(net.units());
  if (allocated != 0) state.SkipWithError("a unit was allocated: not the steady state");
}

void BM_Step(benchmark::State& state) { step_bench(state, learn::RanParams::paper()); }

// The same work as two calls: predict(x), then learn(x, y) (two forward passes).
void BM_PredictThenLearn(benchmark::State& state) { step_bench(state, learn::RanParams::paper(), true); }

void BM_StepPrune(benchmark::State& state) {
  learn::RanParams p;
  p.prune = true;
  p.prune_window = 1u << 30;  // bookkeeping cost only, no unit actually removed
  step_bench(state, p);
}

void BM_EkfStep(benchmark::State& state) {
  learn::RanParams p;
  p.update = learn::Update::ekf;
  step_bench(state, p);
}

// Args: m, path (0 scalar, 1 vectorised).
void sizes(benchmark::internal::Benchmark* b) {
  for (long path : {0, 1}) {
    for (long m : {10, 100, 300, 1000, 3000}) b->Args({m, path});
  }
}
BENCHMARK(BM_Kernel)->Apply(sizes);
BENCHMARK(BM_Predict)->Apply(sizes);
BENCHMARK(BM_Step)->Apply(sizes);
BENCHMARK(BM_PredictThenLearn)->Args({1000, 0})->Args({1000, 1});
BENCHMARK(BM_StepPrune)->Args({1000, 0})->Args({1000, 1});
BENCHMARK(BM_EkfStep)->Args({100, 0})->Args({300, 0})->Args({100, 1})->Args({300, 1})->Unit(benchmark::kMillisecond);

// Console output as usual, plus the ratio table at the end.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      // Plain runs, or with --benchmark_repetitions the median aggregate (which wins).
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if ((r.run_type != Run::RT_Iteration && !median) || r.iterations == 0 || r.error_occurred) continue;
      if (r.run_type == Run::RT_Iteration && r.repetitions > 1) continue;
      std::string name = r.benchmark_name();
      if (median) name = name.substr(0, name.rfind('_'));
      // name: BM_X/m/path
      const auto slash = name.find('/');
      const auto slash2 = name.find('/', slash + 1);
      if (slash == std::string::npos || slash2 == std::string::npos) continue;
      // CPU nanoseconds per call, whatever the display unit: on a shared
      // machine wall time also counts other processes' slices.
      const double ns = r.cpu_accumulated_time * 1e9 / static_cast<double>(r.iterations);
      const int path = std::stoi(name.substr(slash2 + 1));
      times_[path][name.substr(0, slash)][std::stol(name.substr(slash + 1, slash2 - slash - 1))] = ns;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nCPU time per call, scalar | vectorised kernel\n%6s %10s %10s %10s %8s | %10s %10s %10s %8s %8s\n", "m",
                "kernel_ns", "predict_ns", "step_ns", "st/kern", "kernel_ns", "predict_ns", "step_ns", "st/kern",
                "ns/unit");
    auto& sc = times_[0];
    auto& vc = times_[1];
    for (const auto& [m, kernel] : sc["BM_Kernel"]) {
      const double vk = vc["BM_Kernel"][m];
      std::printf("%6ld %10.1f %10.1f %10.1f %8.2f | %10.1f %10.1f %10.1f %8.2f %8.2f\n", m, kernel, sc["BM_Predict"][m],
                  sc["BM_Step"][m], sc["BM_Step"][m] / kernel, vk, vc["BM_Predict"][m], vc["BM_Step"][m],
                  vk > 0 ? vc["BM_Step"][m] / vk : 0.0, vk / static_cast<double>(m));
    }
    for (int path : {0, 1}) {
      for (const auto& [m, ns] : times_[path]["BM_EkfStep"]) {
        std::printf("EKF step m=%ld %s: %.3f ms\n", m, path == 0 ? "scalar" : "vectorised", ns / 1e6);
      }
    }
  }

 private:
  std::map<int, std::map<std::string, std::map<long, double>>> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
