#pragma once
// Which implementation computes the RBF kernel (the squared distance to every
// centre and its exponential, learn/README.md "The vectorised kernel").
// Process-wide: the choice is a property of the machine and of a benchmark
// or test run, not of a network, so it is not stored in model files.

#include <cstddef>
#include <string_view>

namespace learn {

enum class Kernel {
  scalar,      ///< one unit at a time, glibc's exp: the specification's arithmetic, bit for bit
  vectorised,  ///< four units per AVX2 register, the library's own exp (within 1e-12 of scalar)
};

/// True when this CPU runs the vectorised kernel (x86-64 with AVX2 and FMA).
bool vectorised_kernel_available() noexcept;
/// The kernel learn() and predict() use from now on. Asking for `vectorised`
/// on a CPU without AVX2/FMA selects `scalar` (returned).
Kernel set_kernel(Kernel kernel) noexcept;
/// The kernel in use. At start: `vectorised` when available, unless the
/// environment variable OBMS_LEARN_KERNEL=scalar says otherwise.
Kernel kernel() noexcept;
std::string_view to_string(Kernel kernel) noexcept;

namespace detail {
/// For units u in [0, m): d2[u] = sum_i ((x_i - c_ui) * scale_i)^2 (i in
/// order, scale_i = 1 without `scale`) and phi[u] = exp(-(d2[u] * r[u])),
/// with the vectorised kernel. c is m x d row-major. Needs
/// vectorised_kernel_available().
void rbf_kernel_vectorised(const double* x, const double* scale, std::size_t d, std::size_t m, const double* c,
                           const double* r, double* d2, double* phi) noexcept;
/// One block of the vectorised forward pass: phi and d2 (size m, scratch) as
/// rbf_kernel_vectorised, w (m x k unit-major) times phi added into s (k
/// values), and the nearest squared distance returned (+inf for m = 0). For
/// K = 2 the sum over units is taken in four partial sums
/// (learn/README.md says in which order).
double forward_vectorised(const double* x, const double* scale, std::size_t d, std::size_t k, std::size_t m,
                          const double* c, const double* r, const double* w, double* phi, double* d2,
                          double* s) noexcept;
/// An LMS step taken but not yet applied to the centres and weights (Ran
/// defers it into the next forward pass, learn/README.md "The fused LMS
/// step"): that observation's input x (D values), errors e_j and eta * e_j
/// (K = 2 values), 2 * eta, and its Phi_k (one per unit).
struct LmsUpdate {
  const double* x;
  const double* e;
  const double* eta_e;
  double two_eta;
  const double* phi;
};
/// forward_vectorised for K = 2 and the normalised metric, with `pending`
/// applied to each unit's centre (c, m x D) and weights (w, m x 2) just
/// before its distance is taken: the same bits as lms_vectorised followed by
/// forward_vectorised, in one pass over the centres. `phi` may be
/// `pending.phi` (it is overwritten with this input's Phi).
double forward_fused_vectorised(const double* x, std::size_t d, std::size_t m, double* c, const double* r, double* w,
                                const LmsUpdate& pending, double* phi, double* d2, double* s) noexcept;
/// Ran's LMS pass (equations (3) and (4)) with the centre update vectorised;
/// the same bits as the scalar pass.
void lms_vectorised(const double* x, std::size_t d, std::size_t k, std::size_t m, double two_eta, const double* e,
                    const double* eta_e, double* c, double* w, const double* r, const double* phi) noexcept;
/// exp(v) for v <= 0 as the vectorised kernel computes it, one value at a
/// time (for tests).
double kernel_exp(double v) noexcept;
}  // namespace detail

}  // namespace learn
