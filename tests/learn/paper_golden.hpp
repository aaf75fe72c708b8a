#pragma once
// The fixed stream and the digest behind the paper-preset golden numbers in
// test_teach.cpp (PaperUnchanged.*). This header uses only the learn::Ran API
// that existed before the teach options (issue 11), so the very same source
// compiles against the learn/ of the commit before them (a7d30fb); the golden
// numbers were printed by a throwaway program that includes this header and
// links that old learn/ran.cpp (see test_teach.cpp).
//
// Nothing here depends on the standard library's distributions: the inputs
// come from std::mt19937's raw 32-bit output with an exact mapping, and the
// targets are polynomials, so the stream is the same bits on every compiler.

#include <cstdint>
#include <cstring>
#include <random>
#include <span>
#include <vector>

#include "learn/ran.hpp"

namespace paper_golden {

/// Exactly uniform on [-1, 1): v * 2^-31 - 1 (both steps exact in binary64).
inline double uniform(std::mt19937& g) { return static_cast<double>(g()) * (1.0 / 2147483648.0) - 1.0; }

/// A smooth 7-input -> 2-output function with values inside [-1, 1].
inline void target(const double* x, double* y) {
  y[0] = 0.5 * x[0] * x[1] - 0.3 * x[2] + 0.2 * x[3] * x[3] - 0.15 * x[6];
  y[1] = 0.4 * x[4] - 0.3 * x[5] * x[6] + 0.25 * x[0] * x[0] * x[0] + 0.1 * x[1] * x[2];
}

inline constexpr std::size_t kD = 7;
inline constexpr std::size_t kK = 2;

/// `count` rows of 7 inputs then 2 targets. About one row in four repeats the
/// previous input with a jitter below 0.002 per input (a robot that dwells), so a
/// selection gate has something to skip.
inline std::vector<double> stream(std::size_t count, std::uint32_t seed) {
  std::mt19937 g(seed);
  std::vector<double> rows(count * (kD + kK));
  for (std::size_t r = 0; r < count; ++r) {
    double* x = rows.data() + r * (kD + kK);
    const bool dwell = r > 0 && g() % 4 == 0;
    const double* prev = dwell ? x - (kD + kK) : nullptr;
    for (std::size_t i = 0; i < kD; ++i) {
      x[i] = dwell ? prev[i] + 0.002 * uniform(g) : uniform(g);
      if (x[i] > 1.0) x[i] = 1.0;
      if (x[i] < -1.0) x[i] = -1.0;
    }
    target(x, x + kD);
  }
  return rows;
}

/// 64-bit FNV-1a over raw bytes.
inline std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t h = 1469598103934665603ULL) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    h ^= p[i];
    h *= 1099511628211ULL;
  }
  return h;
}

inline std::uint64_t hash_doubles(std::span<const double> v, std::uint64_t h) {
  return fnv1a(v.data(), v.size() * sizeof(double), h);
}

/// What the golden test pins.
struct Digest {
  std::uint64_t units = 0;
  std::uint64_t observations = 0;
  std::uint64_t allocations = 0;     ///< learn() calls that allocated
  std::uint64_t parameters = 0;      ///< FNV-1a of centres, widths, weights, bias (in that order)
  std::uint64_t online = 0;          ///< FNV-1a of every prediction learn() returned before its step
  std::uint64_t probe = 0;           ///< FNV-1a of predict() on 64 fresh inputs after training
  double bias0 = 0, bias1 = 0;       ///< bias after training
  double weight0 = 0, centre0 = 0, width0 = 0;  ///< first unit's first weight, first centre coordinate, width
  double probe0 = 0;                 ///< predict() output 0 on the first probe input
};

/// Trains a fresh D=7, K=2 network with `params` on stream(count, seed) and digests it.
inline Digest run(const learn::RanParams& params, std::size_t count, std::uint32_t seed) {
  learn::Ran net(kD, kK, params);
  const std::vector<double> rows = stream(count, seed);
  Digest d;
  std::uint64_t online = 1469598103934665603ULL;
  for (std::size_t r = 0; r < count; ++r) {
    const double* row = rows.data() + r * (kD + kK);
    double pred[kK];
    const auto info = net.learn(std::span<const double>(row, kD), std::span<const double>(row + kD, kK),
                                std::span<double>(pred, kK));
    d.allocations += info.allocated ? 1 : 0;
    online = fnv1a(pred, sizeof pred, online);
  }
  d.online = online;
  d.units = net.units();
  d.observations = net.observations();
  std::uint64_t h = 1469598103934665603ULL;
  h = hash_doubles(net.centres(), h);
  h = hash_doubles(net.widths(), h);
  h = hash_doubles(net.weights(), h);
  h = hash_doubles(net.bias(), h);
  d.parameters = h;
  d.bias0 = net.bias()[0];
  d.bias1 = net.bias()[1];
  if (net.units() > 0) {
    d.weight0 = net.weights()[0];
    d.centre0 = net.centres()[0];
    d.width0 = net.widths()[0];
  }
  std::mt19937 g(seed + 1000u);
  std::uint64_t p = 1469598103934665603ULL;
  for (int i = 0; i < 64; ++i) {
    double x[kD];
    for (double& v : x) v = uniform(g);
    double y[kK];
    net.predict(std::span<const double>(x, kD), std::span<double>(y, kK));
    if (i == 0) d.probe0 = y[0];
    p = fnv1a(y, sizeof y, p);
  }
  d.probe = p;
  return d;
}

/// The variants pinned: the paper, Platt, the paper with pruning, the paper with EKF.
struct Variant {
  const char* name;
  learn::RanParams params;
  std::size_t count;
  std::uint32_t seed;
};

inline std::vector<Variant> variants() {
  learn::RanParams paper;  // RanParams{} is the paper's preset, before and after issue 11
  learn::RanParams platt = paper;
  platt.criterion = learn::Criterion::error_norm;
  learn::RanParams prune = paper;
  prune.prune = true;
  prune.prune_window = 25;
  learn::RanParams ekf = paper;
  ekf.update = learn::Update::ekf;
  return {{"paper", paper, 600, 11u}, {"platt", platt, 600, 12u}, {"paper_prune", prune, 600, 13u},
          {"paper_ekf", ekf, 120, 14u}};
}

}  // namespace paper_golden
