#pragma once
// The resource-allocating RBF network of the paper (section 3, equations
// (1)-(4)), after Platt (1991) and Kadirkamanathan & Niranjan (1993).
// learn/README.md is the exact specification: order of operations and
// floating-point evaluation order, so two implementations agree bit for bit.
//
// Everything here works in the normalised space ([-1, 1]); see
// learn/normalization.hpp for the physical side. No I/O, no threads.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"

namespace learn {

/// When the prediction error counts as "novel" (the error half of the joint
/// allocation criterion).
enum class Criterion {
  every_output,  ///< the paper: |e_j| > e_min for every output j
  error_norm,    ///< Platt (1991): ||e||_2 > e_min
};

/// How parameters are adapted when no unit is allocated.
enum class Update {
  lms,  ///< the paper: one gradient step, equations (3) and (4)
  ekf,  ///< extended Kalman filter on weights and centres (Kadirkamanathan & Niranjan 1993)
};

/// What decides that an observation gets a new unit.
enum class Allocation {
  error_and_distance,  ///< the paper (and the teach preset): a novel error AND a distant nearest centre
  distance,            ///< distance only: any input farther than eps from every centre (coverage)
};

/// How a new unit's width is chosen.
enum class WidthRule {
  nearest,  ///< the paper: kd * distance to the nearest centre (kd * eps for the first unit)
  shared,   ///< every unit gets the same width `width` (a consolidation may refit it)
};

/// The metric in which distances (allocation, selection) and kernels are measured.
enum class Metric {
  normalised,  ///< the paper: Euclidean in the normalised [-1, 1] inputs
  input_std,   ///< each input divided by its running standard deviation (scale-free)
};

/// Algorithm parameters. Defaults are the paper's preset (section 4).
struct RanParams {
  double eps_min = 0.03;  ///< smallest distance threshold (input units)
  double eps_max = 0.5;   ///< distance threshold at observation 0
  double gamma = 0.9;     ///< decay of the distance threshold per observation, 0 < gamma < 1
  double eta = 0.3;       ///< LMS learning rate
  double kd = 0.5;        ///< overlap factor: width = kd * distance
  double e_min = 0.03;    ///< error threshold (the paper reuses eps_min's symbol; own parameter here)
  Criterion criterion = Criterion::every_output;  ///< error half of the allocation test
  Update update = Update::lms;                    ///< parameter update when not allocating

  bool prune = false;               ///< MRAN-style pruning of units with small contribution
  double prune_threshold = 0.01;    ///< delta: "small" means |w_jk Phi_k| < delta * max_l |w_jl Phi_l| for every j
  std::uint32_t prune_window = 100; ///< M: consecutive small observations before a unit is removed

  double ekf_r = 1.0;   ///< EKF measurement noise variance R (times identity)
  double ekf_p0 = 1.0;  ///< EKF initial variance of a new unit's parameters
  double ekf_q = 0.02;  ///< EKF process noise Q added to the covariance diagonal each step

  // Options beside the paper (learn/README.md, "The teach options"). Their
  // defaults switch each one off, so the paper's preset is unchanged.
  Allocation allocation = Allocation::error_and_distance;  ///< allocation test
  WidthRule width_rule = WidthRule::nearest;               ///< width of a new unit
  double width = 1.2;           ///< shared width (metric units) when width_rule = shared
  Metric metric = Metric::normalised;  ///< distance and kernel metric
  double metric_floor = 0.05;   ///< input_std: smallest per-input scale (normalised units)
  double metric_prior_n = 100;  ///< input_std: weight, in observations, of the prior variance 1/3 (uniform on [-1, 1])
  bool adapt_centres = true;    ///< LMS moves centres (eq. 3); false: only weights, bias and linear term
  bool linear = false;          ///< a linear term: s_j += sum_i L_ji x_i
  double select_distance = 0.0; ///< > 0: an observation trains only if it is this far (metric) from the last one that trained ...
  double select_error = 0.0;    ///< ... or (> 0) its error norm exceeds this
  std::uint32_t keep_samples = 0;  ///< training samples kept for consolidate() (ring, newest kept); 0 = none
  double ridge_lambda = 0.01;   ///< consolidate(): ridge penalty per sample on unit and linear weights (not the bias)
  bool refit_width = false;     ///< consolidate(): also choose the shared width by hold-out error

  /// The paper's preset: the defaults above.
  static RanParams paper();
  /// Platt's error-norm criterion, every other parameter as in the paper.
  static RanParams platt();
  /// The project's recommendation for teaching by driving (learn/README.md
  /// says why each value is what it is).
  static RanParams teach();
  /// A preset by name: "paper", "platt" or "teach" ("bad_param" otherwise).
  static common::Result<RanParams> preset(std::string_view name);

  /// Set one parameter by name, as given on a command line `--set NAME=VALUE`.
  /// Names are the field names above; `criterion` takes 0 (every_output) or
  /// 1 (error_norm), `update` 0 (lms) or 1 (ekf), `prune` 0 or 1.
  /// Unknown name or out-of-range value -> error "bad_param" naming both.
  common::Result<void> set(std::string_view name, double value);
  /// Same, with the value as text: also accepts every_output/error_norm,
  /// lms/ekf and true/false for the enumerated parameters.
  common::Result<void> set(std::string_view name, std::string_view value);
  /// Whole-object check (used before constructing a network and when
  /// loading): every value's range and the constraints between values.
  common::Result<void> validate() const;
  /// True when any option beside the paper is on (the teach path runs).
  bool teach_options() const noexcept;
  /// Each value's own range only (what set() checks).
  common::Result<void> validate_fields() const;

  friend bool operator==(const RanParams&, const RanParams&) = default;
};

/// Text names used in model files and on the command line.
std::string_view to_string(Criterion criterion) noexcept;
std::string_view to_string(Update update) noexcept;
std::string_view to_string(Allocation allocation) noexcept;
std::string_view to_string(WidthRule rule) noexcept;
std::string_view to_string(Metric metric) noexcept;

/// What one learn() call did.
struct StepInfo {
  bool allocated = false;   ///< a unit was added for this observation
  std::size_t pruned = 0;   ///< units removed after this observation
  std::size_t units = 0;    ///< units after the observation
  bool rejected = false;    ///< x or y held a non-finite value: nothing changed, n not advanced
  bool selected = true;     ///< the observation trained the network (false: skipped by the selection gate)
};

/// What consolidate() did.
struct ConsolidateInfo {
  std::size_t samples = 0;    ///< kept samples the fit used
  double rmse_before = 0.0;   ///< over those samples, before the refit (normalised outputs)
  double rmse_after = 0.0;    ///< ... and after
  double width = 0.0;         ///< the shared width after the refit (0 when widths are per unit)
};

/// The full learnable state, for model files and exact continuation.
/// Layout (m units, D inputs, K outputs): centres row-major m x D, widths m,
/// weights unit-major m x K (weights[k*K + j] = w_{j,k+1}), bias K (w_{j0}),
/// prune_counters m (empty unless pruning), covariance p x p row-major with
/// p = K + m*(K+D) (empty unless EKF); see learn/README.md for the parameter
/// order inside the covariance.
struct RanState {
  std::size_t input_dim = 0;          ///< D
  std::size_t output_dim = 0;         ///< K
  std::uint64_t observations = 0;     ///< n, the next observation's index
  std::vector<double> centres;        ///< m*D
  std::vector<double> widths;         ///< m, sigma_k
  std::vector<double> weights;        ///< m*K
  std::vector<double> bias;           ///< K
  std::vector<std::uint32_t> prune_counters;  ///< m or empty
  std::vector<double> covariance;     ///< p*p or empty
  std::vector<double> linear;         ///< K*D (row j: L_j1..L_jD) when params.linear, else empty
  std::uint64_t selected = 0;         ///< observations that trained the network (passed the selection gate)
  std::vector<double> last_selected;  ///< D, the input of the last selected observation (empty before one, or without a gate)
  std::vector<double> input_mean;     ///< D, running mean of the inputs (metric = input_std), else empty
  std::vector<double> input_m2;       ///< D, running sum of squared deviations (Welford), else empty
  std::vector<double> samples;        ///< kept samples, oldest first, each D inputs then K targets
};

/// The network. Copyable (a value); not thread-safe: one owner calls learn(),
/// and the const members too, since with the vectorised kernel the LMS step
/// of an observation is deferred into the next forward pass (learn/README.md
/// "The fused LMS step") and whichever member reads the centres or weights
/// first (predict, centres, weights, state) writes it.
class Ran {
 public:
  /// An empty network (no units, zero bias) for D inputs and K outputs.
  /// Dimensions must be >= 1 and params valid (checked with assert; use
  /// RanParams::validate() at the boundary).
  Ran(std::size_t input_dim, std::size_t output_dim, RanParams params = RanParams::paper());

  /// Rebuild a network from stored state; checks every size and that all
  /// values are finite (widths > 0). Errors name the offending field.
  static common::Result<Ran> from_state(const RanParams& params, RanState state);
  /// Copy of the learnable state.
  RanState state() const;

  /// Network outputs s_j for input x (normalised). x.size() == input_dim(),
  /// y.size() == output_dim(). Never allocates.
  void predict(std::span<const double> x, std::span<double> y) const noexcept;

  /// One observation (x, y): allocation test, then allocation or one
  /// parameter update, then pruning; increments observations().
  /// Never allocates unless a unit is added beyond reserved capacity
  /// (or the EKF covariance grows).
  StepInfo learn(std::span<const double> x, std::span<const double> y) noexcept;
  /// Same, and writes the network's prediction s_j for x made before this
  /// observation changed anything (what predict(x) would have returned) into
  /// `prediction` (size output_dim()): predict + learn in one forward pass.
  StepInfo learn(std::span<const double> x, std::span<const double> y, std::span<double> prediction) noexcept;
  /// A companion of the observation just learned (learn::train's mirrored
  /// copy): learned as learn(x, y) does, except that a selection gate neither
  /// judges it (call it only when that observation was selected) nor makes
  /// its input the last selected one, so the gate keeps comparing each
  /// demonstrated input with the previous demonstrated one.
  StepInfo learn_companion(std::span<const double> x, std::span<const double> y) noexcept;

  /// Refit the output layer (unit weights, linear term, bias) by ridge least
  /// squares over the kept samples, keeping the centres; with refit_width
  /// also the shared width. Needs keep_samples > 0 and at least one kept
  /// sample ("no_samples" otherwise). Allocates; not for a real-time loop.
  common::Result<ConsolidateInfo> consolidate();
  /// Samples currently kept for consolidate().
  std::size_t kept_samples() const noexcept;
  /// Kept sample i, oldest first: D inputs then K targets (i < kept_samples()).
  /// (obms's stop vote reads the held-still targets, issue 28.)
  const double* kept_sample(std::size_t i) const noexcept;
  /// Observations that trained the network (the rest were skipped as not novel).
  std::uint64_t selected() const noexcept { return selected_; }
  /// The per-input scale of the metric (1 for normalised), size D.
  void input_scale(std::span<double> out) const noexcept;

  /// Pre-size storage so that up to `units` units can be added without
  /// touching the heap in learn() (LMS).
  void reserve(std::size_t units);

  /// Number of hidden units m.
  std::size_t units() const noexcept { return widths_.size(); }
  /// D, the network input dimension.
  std::size_t input_dim() const noexcept { return input_dim_; }
  /// K, the number of outputs.
  std::size_t output_dim() const noexcept { return output_dim_; }
  /// n, the index of the next observation (0 for a fresh network).
  std::uint64_t observations() const noexcept { return observations_; }
  /// The parameters the network was built with.
  const RanParams& params() const noexcept { return params_; }
  /// eps(n) = max(eps_max * gamma^n, eps_min) for observation n.
  double distance_threshold(std::uint64_t n) const noexcept;

  /// Read-only views of the parameters (see RanState for layouts).
  /// (centres() and weights() first apply a deferred LMS step: class comment.)
  std::span<const double> centres() const noexcept {
    apply_pending_lms();
    return centres_;
  }
  std::span<const double> widths() const noexcept { return widths_; }
  std::span<const double> weights() const noexcept {
    apply_pending_lms();
    return weights_;
  }
  std::span<const double> bias() const noexcept { return bias_; }

 private:
  void allocate_unit(std::span<const double> x, double width) noexcept;
  void lms_step(std::span<const double> x) noexcept;
  // Writes a deferred LMS step into centres_ and weights_ (no-op without one).
  void apply_pending_lms() const noexcept;
  // The forward pass of predict() and learn() (phi: where Phi_k goes, or
  // nullptr); consumes a deferred LMS step, fused when the kernel can.
  double forward_paper(const double* x, double* phi, double* s) const noexcept;
  void ekf_step(std::span<const double> x) noexcept;
  std::size_t prune_units() noexcept;
  void update_prune_counters() noexcept;
  std::size_t ekf_dim() const noexcept { return output_dim_ + units() * (output_dim_ + input_dim_); }
  bool teach_path() const noexcept;
  // Observation 0 sets the bias to y (README); true when this was it.
  bool begin_observation(std::span<const double> y, std::span<double> prediction) noexcept;
  // The error half of the paper's allocation test, on error_ (criterion).
  bool error_is_novel() const noexcept;
  StepInfo learn_teach(std::span<const double> x, std::span<const double> y, std::span<double> prediction,
                       bool companion = false) noexcept;
  double forward_teach(std::span<const double> x, double* s, double* phi) const noexcept;
  void refresh_metric() noexcept;
  double metric_distance2(std::span<const double> x, const double* c) const noexcept;
  void keep_sample(std::span<const double> x, std::span<const double> y) noexcept;
  double fit_output_layer(const std::vector<double>& xs, const std::vector<double>& ys,
                          std::span<const std::size_t> rows, double width, bool apply, double* val_mse,
                          std::span<const std::size_t> val_rows);

  std::size_t input_dim_;
  std::size_t output_dim_;
  RanParams params_;
  std::uint64_t observations_ = 0;
  double gamma_power_ = 1.0;  // gamma^n as a running product (README: eps schedule)

  // mutable: a deferred LMS step is written in by const readers (the
  // values a caller can observe are always those after the step).
  mutable std::vector<double> centres_;  // m x D row-major
  std::vector<double> widths_;       // m
  std::vector<double> inv_width2_;   // m, 1 / (sigma * sigma), derived
  mutable std::vector<double> weights_;  // m x K unit-major
  std::vector<double> bias_;         // K
  std::vector<std::uint32_t> prune_counters_;  // m when pruning
  std::vector<double> covariance_;   // p x p when EKF
  std::vector<double> linear_;       // K x D when params.linear
  std::uint64_t selected_ = 0;
  std::vector<double> last_selected_;  // D once an observation passed the gate
  std::vector<double> input_mean_;   // D (input_std metric)
  std::vector<double> input_m2_;     // D
  std::vector<double> inv_scale_;    // D, derived: 1 / scale_i (1 for normalised)
  std::vector<double> samples_;      // ring of keep_samples * (D + K)
  std::size_t samples_head_ = 0;     // next slot to write
  std::size_t samples_count_ = 0;    // filled slots

  // Scratch, sized with the network so learn() does not allocate.
  std::vector<double> phi_;          // m; while an LMS step is pending, that step's Phi_k
  // The deferred LMS step (learn/README.md "The fused LMS step"): the
  // observation's input, e_j and eta * e_j; its Phi_k are in phi_.
  mutable bool lms_pending_ = false;
  std::vector<double> pending_x_;      // D
  std::vector<double> pending_e_;      // K
  std::vector<double> pending_eta_e_;  // K
  std::vector<double> error_;        // K
  std::vector<double> out_scratch_;  // K
  std::vector<double> ekf_scratch_;  // EKF work space
};

}  // namespace learn
