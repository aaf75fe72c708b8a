#pragma once
// The generator's random numbers: std::mt19937_64 (its output sequence is
// fixed by the C++ standard) with our own mapping to doubles and integers,
// because std::uniform_real_distribution and friends are implementation
// defined. Same seed, same calls: the same numbers on every platform.

#include <cmath>
#include <cstdint>
#include <random>
#include <string_view>

namespace worldgen {

/// SplitMix64 finaliser: spreads nearby seeds over the whole 64-bit space.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

/// FNV-1a of a name (the family), for seed derivation.
[[nodiscard]] constexpr std::uint64_t fnv1a(std::string_view s) noexcept {
  std::uint64_t h = 0xCBF29CE484222325ULL;
  for (char c : s) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001B3ULL;
  }
  return h;
}

/// The seed of world `index` of `family` under the user's `seed`: each world
/// has its own stream, so world i is the same whatever --count is.
[[nodiscard]] constexpr std::uint64_t world_seed(std::string_view family, std::uint64_t seed,
                                                 std::uint64_t index) noexcept {
  return splitmix64(splitmix64(seed) ^ fnv1a(family) ^ splitmix64(index + 0x5851F42D4C957F2DULL));
}

/// A deterministic random stream.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  /// Uniform in [0, 1): the top 53 bits of one draw.
  double uniform01() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  /// Uniform in [lo, hi], rounded to a multiple of `step` and kept inside the
  /// range (drawn parameters are round numbers: cm, degrees).
  double quantized(double lo, double hi, double step) {
    // Dividing by the whole number of steps per unit gives the double
    // nearest to k * step (3.15, not 3.1500000000000004).
    const double per_unit = std::round(1.0 / step);
    const double v = per_unit >= 1.0 ? std::round(uniform(lo, hi) * per_unit) / per_unit
                                     : std::round(uniform(lo, hi) / step) * step;
    return v < lo ? lo : (v > hi ? hi : v);
  }
  /// Uniform integer in [lo, hi] (rejection sampling, no modulo bias).
  int integer(int lo, int hi) {
    if (hi <= lo) return lo;
    const std::uint64_t span = static_cast<std::uint64_t>(hi - lo) + 1;
    const std::uint64_t limit = UINT64_MAX - UINT64_MAX % span;
    std::uint64_t x = engine_();
    while (x >= limit) x = engine_();
    return lo + static_cast<int>(x % span);
  }
  /// +1 or -1 with equal odds.
  int sign() { return (engine_() >> 63) != 0 ? 1 : -1; }

 private:
  std::mt19937_64 engine_;
};

}  // namespace worldgen
