// The vectorised RBF kernel (learn/README.md, "The vectorised kernel").
//
// Four units per 256-bit register, one lane per unit: each lane sums its
// unit's squared differences in input order, exactly as the scalar path does,
// so d2 is the same bits. The exponential is this file's own (glibc has no
// vector exp that equals its scalar one), within about 1 ulp of glibc's.
//
// The build targets baseline x86-64, so the AVX2 code is compiled for that
// one function (target attribute) and chosen at run time by a CPU check.

#include "learn/kernel.hpp"

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <limits>
#include <string_view>

#if defined(__x86_64__)
#include <immintrin.h>
#define OBMS_KERNEL_X86 1
#endif

namespace learn {

namespace {

// exp(v) = 2^n * exp(rr), n = round(v / ln 2), rr = v - n ln 2 in
// [-ln2/2, ln2/2]: exp(rr) by its Taylor polynomial to rr^13 (the first term
// left out is below 4e-18 relative there), evaluated with fused
// multiply-adds (Estrin's scheme below). ln 2 in two parts (fdlibm's) keeps rr exact enough.
constexpr double kLog2e = 1.4426950408889634074;
constexpr double kLn2Hi = 6.93147180369123816490e-01;
constexpr double kLn2Lo = 1.90821492927058770002e-10;
constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
// Below this exp(v) < 3.3e-308: the result is 0 (glibc gives a subnormal or
// 0 there, a difference below 3.3e-308).
constexpr double kUnder = -708.0;
constexpr int kDegree = 13;
// Units per chunk of the fused LMS step (fused_kernel_avx2): 64 centres at
// D = 8 are 4 KiB, well inside L1 (16 was slower, 256 about the same, as
// measured under load).
constexpr std::size_t kFuseChunk = 64;

constexpr std::array<double, kDegree + 1> taylor() {
  std::array<double, kDegree + 1> c{};
  double factorial = 1.0;  // n! is exact in binary64 up to 22!
  for (int n = 0; n <= kDegree; ++n) {
    if (n > 0) factorial *= n;
    c[static_cast<std::size_t>(n)] = 1.0 / factorial;
  }
  return c;
}
constexpr std::array<double, kDegree + 1> kTaylor = taylor();

Kernel initial_kernel() noexcept {
  const char* env = std::getenv("OBMS_LEARN_KERNEL");
  if (env != nullptr && std::string_view(env) == "scalar") return Kernel::scalar;
  return vectorised_kernel_available() ? Kernel::vectorised : Kernel::scalar;
}

std::atomic<Kernel>& current() noexcept {
  static std::atomic<Kernel> k{initial_kernel()};
  return k;
}

// The Taylor polynomial by Estrin's scheme (shorter dependency chains than
// Horner, so four-unit groups overlap). Written once for the lanes (V =
// __m256d) and once for kernel_exp (V = double): the same operations.
#define OBMS_ESTRIN(V, FMA, MUL, SPLAT, rr)                   \
  const V r2 = MUL(rr, rr);                                  \
  const V r4 = MUL(r2, r2);                                  \
  const V r8 = MUL(r4, r4);                                  \
  const V p01 = FMA(SPLAT(kTaylor[1]), rr, SPLAT(kTaylor[0])); \
  const V p23 = FMA(SPLAT(kTaylor[3]), rr, SPLAT(kTaylor[2])); \
  const V p45 = FMA(SPLAT(kTaylor[5]), rr, SPLAT(kTaylor[4])); \
  const V p67 = FMA(SPLAT(kTaylor[7]), rr, SPLAT(kTaylor[6])); \
  const V p89 = FMA(SPLAT(kTaylor[9]), rr, SPLAT(kTaylor[8])); \
  const V pab = FMA(SPLAT(kTaylor[11]), rr, SPLAT(kTaylor[10])); \
  const V pcd = FMA(SPLAT(kTaylor[13]), rr, SPLAT(kTaylor[12])); \
  const V q0 = FMA(p23, r2, p01);                            \
  const V q1 = FMA(p67, r2, p45);                            \
  const V q2 = FMA(pab, r2, p89);                            \
  const V q01 = FMA(q1, r4, q0);                             \
  const V q23 = FMA(pcd, r4, q2);                            \
  const V poly = FMA(q23, r8, q01)

#ifdef OBMS_KERNEL_X86
__attribute__((target("avx2,fma"))) inline __m256d exp4(__m256d v) noexcept {
  const __m256d shift = _mm256_set1_pd(kShift);
  const __m256d kd = _mm256_add_pd(_mm256_mul_pd(v, _mm256_set1_pd(kLog2e)), shift);
  const __m256d n = _mm256_sub_pd(kd, shift);
  __m256d rr = _mm256_fnmadd_pd(n, _mm256_set1_pd(kLn2Hi), v);
  rr = _mm256_fnmadd_pd(n, _mm256_set1_pd(kLn2Lo), rr);
  OBMS_ESTRIN(__m256d, _mm256_fmadd_pd, _mm256_mul_pd, _mm256_set1_pd, rr);
  // 2^n: n sits in the low bits of kd's representation; (bits + 1023) << 52
  // keeps only n + 1023, the biased exponent (n >= -1021 above kUnder).
  const __m256i bits = _mm256_add_epi64(_mm256_castpd_si256(kd), _mm256_set1_epi64x(1023));
  const __m256d scale = _mm256_castsi256_pd(_mm256_slli_epi64(bits, 52));
  const __m256d under = _mm256_cmp_pd(v, _mm256_set1_pd(kUnder), _CMP_LT_OQ);
  return _mm256_andnot_pd(under, _mm256_mul_pd(poly, scale));
}

// Columns i and i+1 of four rows (units) that start at p0..p3: lane l of
// *lo holds p_l[i], of *hi p_l[i+1]. Two 128-bit loads per row and two
// unpacks: no gather (slow on every x86 we have measured).
__attribute__((target("avx2,fma"))) inline void columns2(const double* p0, const double* p1, const double* p2,
                                                         const double* p3, std::size_t i, __m256d* lo,
                                                         __m256d* hi) noexcept {
  const __m256d a = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p0 + i)), _mm_loadu_pd(p2 + i), 1);
  const __m256d b = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p1 + i)), _mm_loadu_pd(p3 + i), 1);
  *lo = _mm256_unpacklo_pd(a, b);
  *hi = _mm256_unpackhi_pd(a, b);
}

// ((x_i - col) * scale_i)^2, lane by lane.
template <bool Scaled>
__attribute__((target("avx2,fma"))) inline __m256d square(const double* x, const double* scale, std::size_t i,
                                                         __m256d col) noexcept {
  __m256d diff = _mm256_sub_pd(_mm256_set1_pd(x[i]), col);
  if constexpr (Scaled) diff = _mm256_mul_pd(diff, _mm256_set1_pd(scale[i]));
  return _mm256_mul_pd(diff, diff);
}

// acc + ((x_i - col) * scale_i)^2, lane by lane.
template <bool Scaled>
__attribute__((target("avx2,fma"))) inline __m256d add_square(__m256d acc, const double* x, const double* scale,
                                                             std::size_t i, __m256d col) noexcept {
  return _mm256_add_pd(acc, square<Scaled>(x, scale, i, col));
}

// d2 of four units whose rows start at p0..p3, each lane summed in input
// order. The scalar sum starts 0.0 + q_1; as q_1 is a square (+0 or more, or
// NaN), that addition returns q_1 itself, bit for bit, and is left out.
template <bool Scaled, std::size_t DC>
__attribute__((target("avx2,fma"))) inline __m256d distance4(const double* x, const double* scale, std::size_t d_rt,
                                                            const double* p0, const double* p1, const double* p2,
                                                            const double* p3) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  if (d == 1) return square<Scaled>(x, scale, 0, _mm256_setr_pd(p0[0], p1[0], p2[0], p3[0]));
  __m256d lo;
  __m256d hi;
  columns2(p0, p1, p2, p3, 0, &lo, &hi);
  __m256d acc = add_square<Scaled>(square<Scaled>(x, scale, 0, lo), x, scale, 1, hi);
  std::size_t i = 2;
  for (; i + 2 <= d; i += 2) {
    columns2(p0, p1, p2, p3, i, &lo, &hi);
    acc = add_square<Scaled>(acc, x, scale, i, lo);
    acc = add_square<Scaled>(acc, x, scale, i + 1, hi);
  }
  if (i < d) acc = add_square<Scaled>(acc, x, scale, i, _mm256_setr_pd(p0[i], p1[i], p2[i], p3[i]));
  return acc;
}

// phi[u] = exp(-(d2[u] * r[u])) for u in [0, m), four lanes at a time; the
// last 1-3 units repeat the last unit in the unused lanes, whose results are
// not stored. A pass of its own, after the distances: exp4 is a long
// dependency chain, and with nothing else in the loop many groups' chains
// overlap (measured faster than the exponential inside the distance loop).
__attribute__((target("avx2,fma"))) inline void exp_pass(std::size_t m, const double* r, const double* d2,
                                                         double* phi) noexcept {
  const __m256d minus = _mm256_set1_pd(-0.0);
  std::size_t u = 0;
  for (; u + 4 <= m; u += 4) {
    const __m256d arg = _mm256_xor_pd(_mm256_mul_pd(_mm256_loadu_pd(d2 + u), _mm256_loadu_pd(r + u)), minus);
    _mm256_storeu_pd(phi + u, exp4(arg));
  }
  if (u == m) return;
  const std::size_t left = m - u;  // 1..3
  double du[4];
  double ru[4];
  long long store[4];
  for (std::size_t l = 0; l < 4; ++l) {
    const std::size_t unit = u + (l < left ? l : left - 1);
    du[l] = d2[unit];
    ru[l] = r[unit];
    store[l] = l < left ? -1 : 0;
  }
  const __m256i mask = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(store));
  const __m256d arg = _mm256_xor_pd(_mm256_mul_pd(_mm256_loadu_pd(du), _mm256_loadu_pd(ru)), minus);
  _mm256_maskstore_pd(phi + u, mask, exp4(arg));
}

// d2 of every unit, four units per step (the last 1-3 units repeat the last
// unit in the unused lanes, whose results are not stored); then exp_pass.
template <bool Scaled, std::size_t DC = 0>
__attribute__((target("avx2,fma"))) void kernel_avx2(const double* x, const double* scale, std::size_t d_rt,
                                                     std::size_t m, const double* c, const double* r, double* d2,
                                                     double* phi) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  std::size_t u = 0;
  for (; u + 4 <= m; u += 4) {
    const double* cu = c + u * d;
    _mm256_storeu_pd(d2 + u, distance4<Scaled, DC>(x, scale, d, cu, cu + d, cu + 2 * d, cu + 3 * d));
  }
  if (u < m) {
    const std::size_t left = m - u;  // 1..3
    const double* row[4];
    long long store[4];
    for (std::size_t l = 0; l < 4; ++l) {
      row[l] = c + (u + (l < left ? l : left - 1)) * d;
      store[l] = l < left ? -1 : 0;
    }
    const __m256i mask = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(store));
    _mm256_maskstore_pd(d2 + u, mask, distance4<Scaled, DC>(x, scale, d, row[0], row[1], row[2], row[3]));
  }
  exp_pass(m, r, d2, phi);
}

// One forward block: phi and d2 as kernel_avx2, then the nearest centre and,
// for K = 2, s_j in four partial sums per output (lane l takes units
// u = l mod 4) added as (l0 + l1) + (l2 + l3) at the end; for other K, and
// for the last 1-3 units, s_j unit by unit in order.
// The part after the kernel (shared with the fused pass below): the nearest
// centre and the sums over the block's d2, phi and weights.
__attribute__((target("avx2,fma"))) double finish_forward(std::size_t k, std::size_t m, const double* w,
                                                          const double* phi, const double* d2, double* s) noexcept {
  __m256d nearest4 = _mm256_set1_pd(std::numeric_limits<double>::infinity());
  std::size_t u = 0;
  if (k == 2) {
    // acc lanes: [s0, s1, s0, s1] of units (0, 0, 1, 1) and (2, 2, 3, 3).
    __m256d acc01 = _mm256_setzero_pd();
    __m256d acc23 = _mm256_setzero_pd();
    for (; u + 4 <= m; u += 4) {
      nearest4 = _mm256_min_pd(nearest4, _mm256_loadu_pd(d2 + u));
      const __m256d p = _mm256_loadu_pd(phi + u);
      const __m256d p01 = _mm256_permute4x64_pd(p, 0x50);  // p0 p0 p1 p1
      const __m256d p23 = _mm256_permute4x64_pd(p, 0xFA);  // p2 p2 p3 p3
      acc01 = _mm256_add_pd(acc01, _mm256_mul_pd(_mm256_loadu_pd(w + u * 2), p01));
      acc23 = _mm256_add_pd(acc23, _mm256_mul_pd(_mm256_loadu_pd(w + u * 2 + 4), p23));
    }
    double a[4];
    double b[4];
    _mm256_storeu_pd(a, acc01);
    _mm256_storeu_pd(b, acc23);
    s[0] += (a[0] + a[2]) + (b[0] + b[2]);
    s[1] += (a[1] + a[3]) + (b[1] + b[3]);
  } else {
    for (; u + 4 <= m; u += 4) nearest4 = _mm256_min_pd(nearest4, _mm256_loadu_pd(d2 + u));
    u = 0;
  }
  double near[4];
  _mm256_storeu_pd(near, nearest4);
  double nearest = std::min(std::min(near[0], near[1]), std::min(near[2], near[3]));
  for (std::size_t v = k == 2 ? u : 0; v < m; ++v) {
    if (v >= u || k != 2) nearest = d2[v] < nearest ? d2[v] : nearest;
    for (std::size_t j = 0; j < k; ++j) s[j] += w[v * k + j] * phi[v];
  }
  return nearest;
}

__attribute__((target("avx2,fma"))) double forward_avx2(const double* x, const double* scale, std::size_t d,
                                                        std::size_t k, std::size_t m, const double* c,
                                                        const double* r, const double* w, double* phi,
                                                        double* d2, double* s) noexcept {
  if (scale != nullptr) kernel_avx2<true>(x, scale, d, m, c, r, d2, phi);
  else if (d == 8) kernel_avx2<false, 8>(x, nullptr, d, m, c, r, d2, phi);
  else kernel_avx2<false>(x, nullptr, d, m, c, r, d2, phi);
  return finish_forward(k, m, w, phi, d2, s);
}

// The LMS pass of ran.cpp (lms_pass): element-wise, no FMA, every sum in the
// scalar pass's order, so the same bits as the scalar pass given the same
// Phi. The centre update runs four inputs at a time; for K = 2, g, the
// coefficient and the weight update run four units at a time.
template <std::size_t DC>
__attribute__((target("avx2,fma"))) inline void move_centre(const double* x, std::size_t d_rt, double* c,
                                                            double coef) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  const __m256d cf = _mm256_set1_pd(coef);
  std::size_t i = 0;
  for (; i + 4 <= d; i += 4) {
    const __m256d ci = _mm256_loadu_pd(c + i);
    _mm256_storeu_pd(c + i, _mm256_add_pd(ci, _mm256_mul_pd(cf, _mm256_sub_pd(_mm256_loadu_pd(x + i), ci))));
  }
  for (; i < d; ++i) c[i] += coef * (x[i] - c[i]);
}

// Four units' g_k, coef_k (into coef4[0..4)) and weight step (eq. 4) for
// K = 2: the arithmetic lms_avx2 and the fused pass's lms_weights_k2 share.
// `wu` is the first unit's two weights, `r4` and `p4` the four units' r_k
// and Phi_k; ev = (e0 e1 e0 e1), eev = (eta e0, eta e1, ...), two_eta4 = 2 eta.
__attribute__((target("avx2,fma"))) inline void lms_weights_k2_group4(double* wu, const double* r4, const double* p4,
                                                                      __m256d ev, __m256d eev, __m256d two_eta4,
                                                                      double* coef4) noexcept {
  // g = (0.0 + w_0 e_0) + w_1 e_1 as the scalar loop: +0.0 on the even
  // lanes, -0.0 (which changes nothing, not even a zero's sign) on the odd.
  const __m256d zero_first = _mm256_setr_pd(0.0, -0.0, 0.0, -0.0);
  const __m256d w01 = _mm256_loadu_pd(wu);
  const __m256d w23 = _mm256_loadu_pd(wu + 4);
  const __m256d a = _mm256_add_pd(zero_first, _mm256_mul_pd(w01, ev));
  const __m256d b = _mm256_add_pd(zero_first, _mm256_mul_pd(w23, ev));
  const __m256d g = _mm256_permute4x64_pd(_mm256_hadd_pd(a, b), 0xD8);  // g0 g1 g2 g3
  const __m256d p = _mm256_loadu_pd(p4);
  _mm256_storeu_pd(coef4, _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(two_eta4, _mm256_loadu_pd(r4)), p), g));
  _mm256_storeu_pd(wu, _mm256_add_pd(w01, _mm256_mul_pd(eev, _mm256_permute4x64_pd(p, 0x50))));
  _mm256_storeu_pd(wu + 4, _mm256_add_pd(w23, _mm256_mul_pd(eev, _mm256_permute4x64_pd(p, 0xFA))));
}

template <std::size_t DC, std::size_t KC>
__attribute__((target("avx2,fma"))) void lms_avx2(const double* __restrict x, std::size_t d_rt, std::size_t k_rt,
                                                  std::size_t m, double two_eta, const double* __restrict e,
                                                  const double* __restrict eta_e, double* __restrict c,
                                                  double* __restrict w, const double* __restrict r,
                                                  const double* __restrict phi) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  const std::size_t k = KC != 0 ? KC : k_rt;
  std::size_t u = 0;
  if (k == 2) {
    const __m256d ev = _mm256_setr_pd(e[0], e[1], e[0], e[1]);
    const __m256d eev = _mm256_setr_pd(eta_e[0], eta_e[1], eta_e[0], eta_e[1]);
    const __m256d two_eta4 = _mm256_set1_pd(two_eta);
    double coef[4];
    for (; u + 4 <= m; u += 4) {
      lms_weights_k2_group4(w + u * 2, r + u, phi + u, ev, eev, two_eta4, coef);
      for (std::size_t l = 0; l < 4; ++l) move_centre<DC>(x, d, c + (u + l) * d, coef[l]);
    }
  }
  for (; u < m; ++u) {
    double* wu = w + u * k;
    double g = 0.0;
    for (std::size_t j = 0; j < k; ++j) g += wu[j] * e[j];
    move_centre<DC>(x, d, c + u * d, two_eta * r[u] * phi[u] * g);
    for (std::size_t j = 0; j < k; ++j) wu[j] += eta_e[j] * phi[u];
  }
}

// Rows of four units, transposed in registers: in lane l of col[i] the
// value row_l[i].
__attribute__((target("avx2,fma"))) inline void transpose4(__m256d r0, __m256d r1, __m256d r2, __m256d r3,
                                                           __m256d* col) noexcept {
  const __m256d t0 = _mm256_unpacklo_pd(r0, r1);  // r0[0] r1[0] r0[2] r1[2]
  const __m256d t1 = _mm256_unpackhi_pd(r0, r1);  // r0[1] r1[1] r0[3] r1[3]
  const __m256d t2 = _mm256_unpacklo_pd(r2, r3);
  const __m256d t3 = _mm256_unpackhi_pd(r2, r3);
  col[0] = _mm256_permute2f128_pd(t0, t2, 0x20);
  col[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  col[2] = _mm256_permute2f128_pd(t0, t2, 0x31);
  col[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

// The pending step's g_k, coef_k and weight update (eq. 4) for units [0, n),
// four at a time as lms_avx2; coef[0..n) receives coef_k for the centres.
__attribute__((target("avx2,fma"))) inline void lms_weights_k2(std::size_t n, const detail::LmsUpdate& pending,
                                                               double* w, const double* r, const double* phi_old,
                                                               double* coef) noexcept {
  const double* e = pending.e;
  const double* eta_e = pending.eta_e;
  const __m256d ev = _mm256_setr_pd(e[0], e[1], e[0], e[1]);
  const __m256d eev = _mm256_setr_pd(eta_e[0], eta_e[1], eta_e[0], eta_e[1]);
  const __m256d two_eta4 = _mm256_set1_pd(pending.two_eta);
  std::size_t u = 0;
  for (; u + 4 <= n; u += 4) lms_weights_k2_group4(w + u * 2, r + u, phi_old + u, ev, eev, two_eta4, coef + u);
  for (; u < n; ++u) {
    double* wu = w + u * 2;
    double g = 0.0;
    for (std::size_t j = 0; j < 2; ++j) g += wu[j] * e[j];
    coef[u] = pending.two_eta * r[u] * phi_old[u] * g;
    for (std::size_t j = 0; j < 2; ++j) wu[j] += eta_e[j] * phi_old[u];
  }
}

// The fused pass (K = 2, normalised metric): the pending LMS step of the
// previous observation (lms_avx2's arithmetic, with that observation's
// input, errors and Phi), then this observation's d2 and Phi (kernel_avx2's
// arithmetic), a chunk of units at a time: first the chunk's weights and
// coefficients, then per four-unit group the centres updated, stored and
// kept in registers, whose transposes the distances take. So every centre
// is read and written once per step. `phi` may be `pending.phi` (learn()
// keeps both in one array): a chunk's old Phi is read before its new Phi is
// stored.
template <std::size_t DC>
__attribute__((target("avx2,fma"))) void fused_kernel_avx2(const double* x, std::size_t d_rt, std::size_t m,
                                                           double* c, const double* r, double* w,
                                                           const detail::LmsUpdate& pending, double* phi,
                                                           double* d2) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  const double* xp = pending.x;
  constexpr std::size_t kChunk = kFuseChunk;
  alignas(32) double coef[kChunk];
  for (std::size_t b = 0; b < m; b += kChunk) {
    const std::size_t n = std::min(kChunk, m - b);
    lms_weights_k2(n, pending, w + b * 2, r + b, pending.phi + b, coef);
    double* cb = c + b * d;
    std::size_t u = 0;
    if constexpr (DC == 8) {
      const __m256d x_lo = _mm256_loadu_pd(xp);
      const __m256d x_hi = _mm256_loadu_pd(xp + 4);
      for (; u + 4 <= n; u += 4) {
        double* cu = cb + u * 8;
        __m256d lo[4];
        __m256d hi[4];
#pragma GCC unroll 4
        for (std::size_t l = 0; l < 4; ++l) {
          const __m256d cf = _mm256_broadcast_sd(coef + u + l);
          double* row = cu + l * 8;
          const __m256d c_lo = _mm256_loadu_pd(row);
          const __m256d c_hi = _mm256_loadu_pd(row + 4);
          lo[l] = _mm256_add_pd(c_lo, _mm256_mul_pd(cf, _mm256_sub_pd(x_lo, c_lo)));
          hi[l] = _mm256_add_pd(c_hi, _mm256_mul_pd(cf, _mm256_sub_pd(x_hi, c_hi)));
          _mm256_storeu_pd(row, lo[l]);
          _mm256_storeu_pd(row + 4, hi[l]);
        }
        __m256d col[8];
        transpose4(lo[0], lo[1], lo[2], lo[3], col);
        transpose4(hi[0], hi[1], hi[2], hi[3], col + 4);
        __m256d acc = square<false>(x, nullptr, 0, col[0]);  // 0.0 + q_1 = q_1 (distance4)
#pragma GCC unroll 8
        for (std::size_t i = 1; i < 8; ++i) acc = add_square<false>(acc, x, nullptr, i, col[i]);
        _mm256_storeu_pd(d2 + b + u, acc);
      }
      exp_pass(u, r + b, d2 + b, phi + b);
    }
    // Other D, and the chunk's last 1-3 units: update, then kernel_avx2 on
    // the updated rows.
    for (std::size_t v = u; v < n; ++v) move_centre<DC>(xp, d, cb + v * d, coef[v]);
    if (u < n) kernel_avx2<false, DC>(x, nullptr, d, n - u, cb + u * d, r + b + u, d2 + b + u, phi + b + u);
  }
}
#endif

}  // namespace

bool vectorised_kernel_available() noexcept {
#ifdef OBMS_KERNEL_X86
  static const bool available = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return available;
#else
  return false;
#endif
}

Kernel set_kernel(Kernel kernel) noexcept {
  if (kernel == Kernel::vectorised && !vectorised_kernel_available()) kernel = Kernel::scalar;
  current().store(kernel, std::memory_order_relaxed);
  return kernel;
}

Kernel kernel() noexcept { return current().load(std::memory_order_relaxed); }

std::string_view to_string(Kernel kernel) noexcept { return kernel == Kernel::scalar ? "scalar" : "vectorised"; }

namespace detail {

void rbf_kernel_vectorised(const double* x, const double* scale, std::size_t d, std::size_t m, const double* c,
                           const double* r, double* d2, double* phi) noexcept {
#ifdef OBMS_KERNEL_X86
  if (m == 0) return;
  if (scale != nullptr) kernel_avx2<true>(x, scale, d, m, c, r, d2, phi);
  else if (d == 8) kernel_avx2<false, 8>(x, nullptr, d, m, c, r, d2, phi);
  else kernel_avx2<false>(x, nullptr, d, m, c, r, d2, phi);
#else
  (void)x, (void)scale, (void)d, (void)m, (void)c, (void)r, (void)d2, (void)phi;
#endif
}

double forward_vectorised(const double* x, const double* scale, std::size_t d, std::size_t k, std::size_t m,
                          const double* c, const double* r, const double* w, double* phi, double* d2,
                          double* s) noexcept {
#ifdef OBMS_KERNEL_X86
  return forward_avx2(x, scale, d, k, m, c, r, w, phi, d2, s);
#else
  (void)x, (void)scale, (void)d, (void)k, (void)m, (void)c, (void)r, (void)w, (void)phi, (void)d2, (void)s;
  return 0.0;
#endif
}

double forward_fused_vectorised(const double* x, std::size_t d, std::size_t m, double* c, const double* r, double* w,
                                const LmsUpdate& pending, double* phi, double* d2, double* s) noexcept {
#ifdef OBMS_KERNEL_X86
  if (d == 8) fused_kernel_avx2<8>(x, d, m, c, r, w, pending, phi, d2);
  else fused_kernel_avx2<0>(x, d, m, c, r, w, pending, phi, d2);
  return finish_forward(2, m, w, phi, d2, s);
#else
  (void)x, (void)d, (void)m, (void)c, (void)r, (void)w, (void)pending, (void)phi, (void)d2, (void)s;
  return 0.0;
#endif
}

void lms_vectorised(const double* x, std::size_t d, std::size_t k, std::size_t m, double two_eta, const double* e,
                    const double* eta_e, double* c, double* w, const double* r, const double* phi) noexcept {
#ifdef OBMS_KERNEL_X86
  if (d == 8 && k == 2) lms_avx2<8, 2>(x, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (k == 2) lms_avx2<0, 2>(x, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else lms_avx2<0, 0>(x, d, k, m, two_eta, e, eta_e, c, w, r, phi);
#else
  (void)x, (void)d, (void)k, (void)m, (void)two_eta, (void)e, (void)eta_e, (void)c, (void)w, (void)r, (void)phi;
#endif
}

namespace {
double mul1(double a, double b) noexcept { return a * b; }
}  // namespace

double kernel_exp(double v) noexcept {
  // The lane arithmetic of exp4, one value: same operations, same order.
  const double kd = v * kLog2e + kShift;
  const double n = kd - kShift;
  double rr = std::fma(-n, kLn2Hi, v);
  rr = std::fma(-n, kLn2Lo, rr);
  OBMS_ESTRIN(double, std::fma, mul1, +, rr);
  std::uint64_t bits = 0;
  std::memcpy(&bits, &kd, sizeof bits);
  bits = (bits + 1023u) << 52;
  double scale = 0;
  std::memcpy(&scale, &bits, sizeof scale);
  return v < kUnder ? 0.0 : poly * scale;
}

}  // namespace detail

}  // namespace learn
