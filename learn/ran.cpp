// The resource-allocating network (Platt 1991; the paper's section 3) and
// the teach options. Over 500 lines on purpose: allocation, the LMS/EKF
// updates, pruning and consolidation all act on one packed state (ran.hpp),
// and keeping them together is what lets each step be checked for zero
// allocations and bit-exact continuation.

#include "learn/ran.hpp"

#include "learn/kernel.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cassert>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>

namespace learn {

namespace {

using common::fail;

bool finite(double v) noexcept { return std::isfinite(v); }

std::string num(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// gamma^n as the running product 1*gamma*gamma*... (n factors), stopped as
// soon as the schedule reaches its floor: after that eps(n) = eps_min for
// every later n, so the exact product no longer matters (README).
double gamma_power_for(const RanParams& p, std::uint64_t n) noexcept {
  double power = 1.0;
  for (std::uint64_t i = 0; i < n; ++i) {
    if (p.eps_max * power <= p.eps_min) break;
    power *= p.gamma;
  }
  return power;
}

// The two hot loops, written once and instantiated with compile-time sizes
// for the common shapes (DC/KC = 0 means "the runtime value"). Fixed sizes let
// the compiler unroll and vectorise the element-wise centre update; every
// reduction keeps the README's left-to-right order, so all instantiations give
// the same bits.
template <std::size_t DC, std::size_t KC, bool StorePhi = true>
double forward_pass(const double* __restrict x, std::size_t d_rt, std::size_t k_rt, std::size_t m,
                    const double* __restrict c, const double* __restrict w, const double* __restrict r,
                    double* __restrict phi, double* __restrict s) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  const std::size_t k = KC != 0 ? KC : k_rt;
  double nearest_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t u = 0; u < m; ++u, c += d, w += k) {
    double d2 = 0.0;
    for (std::size_t i = 0; i < d; ++i) {
      const double diff = x[i] - c[i];
      d2 += diff * diff;
    }
    nearest_d2 = d2 < nearest_d2 ? d2 : nearest_d2;
    const double ph = std::exp(-(d2 * r[u]));
    if constexpr (StorePhi) phi[u] = ph;
    for (std::size_t j = 0; j < k; ++j) s[j] += w[j] * ph;
  }
  return nearest_d2;
}

// The units a block of kBlock at a time, with stack buffers (so predict()
// stays const and never allocates): `block(b, n, phi_b, d2)` runs units
// [b, b + n) and returns their nearest squared distance; the nearest over all.
template <class Block>
double over_blocks(std::size_t m, double* phi, Block&& block) noexcept {
  constexpr std::size_t kBlock = 256;
  double d2[kBlock];
  double phi_local[kBlock];
  double nearest_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < m; b += kBlock) {
    const std::size_t n = std::min(kBlock, m - b);
    const double near = block(b, n, phi != nullptr ? phi + b : phi_local, d2);
    nearest_d2 = near < nearest_d2 ? near : nearest_d2;
  }
  return nearest_d2;
}

// The vectorised forward pass (Kernel::vectorised).
double forward_vectorised(const double* x, const double* scale, std::size_t d, std::size_t k, std::size_t m,
                          const double* c, const double* w, const double* r, double* phi, double* s) noexcept {
  return over_blocks(m, phi, [&](std::size_t b, std::size_t n, double* ph, double* d2) {
    return detail::forward_vectorised(x, scale, d, k, n, c + b * d, r + b, w + b * k, ph, d2, s);
  });
}

// forward_vectorised with a deferred LMS step applied on the way
// (detail::forward_fused_vectorised), in the same blocks, so the output sums
// are added in the same order.
double forward_fused(const double* x, std::size_t d, std::size_t m, double* c, double* w, const double* r,
                     const detail::LmsUpdate& pending, double* phi, double* s) noexcept {
  return over_blocks(m, phi, [&](std::size_t b, std::size_t n, double* ph, double* d2) {
    detail::LmsUpdate block = pending;
    block.phi = pending.phi + b;
    return detail::forward_fused_vectorised(x, d, n, c + b * d, r + b, w + b * 2, block, ph, d2, s);
  });
}

template <std::size_t DC, std::size_t KC>
void lms_pass(const double* __restrict x, std::size_t d_rt, std::size_t k_rt, std::size_t m, double two_eta,
              const double* __restrict e, const double* __restrict eta_e, double* __restrict c,
              double* __restrict w, const double* __restrict r, const double* __restrict phi) noexcept {
  const std::size_t d = DC != 0 ? DC : d_rt;
  const std::size_t k = KC != 0 ? KC : k_rt;
  for (std::size_t u = 0; u < m; ++u, c += d, w += k) {
    // (3) uses the weights before the step, so g is taken before (4) below.
    double g = 0.0;
    for (std::size_t j = 0; j < k; ++j) g += w[j] * e[j];
    const double coef = two_eta * r[u] * phi[u] * g;
    for (std::size_t i = 0; i < d; ++i) c[i] += coef * (x[i] - c[i]);
    for (std::size_t j = 0; j < k; ++j) w[j] += eta_e[j] * phi[u];
  }
}

// The LMS pass of the kernel in use (both give the same bits).
void lms_any(const double* xp, std::size_t d, std::size_t k, std::size_t m, double two_eta, const double* e,
             const double* eta_e, double* c, double* w, const double* r, const double* phi) noexcept {
  if (kernel() == Kernel::vectorised) detail::lms_vectorised(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (d == 8 && k == 2) lms_pass<8, 2>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (d == 7 && k == 2) lms_pass<7, 2>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (d == 9 && k == 2) lms_pass<9, 2>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (k == 2) lms_pass<0, 2>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else if (k == 1) lms_pass<0, 1>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
  else lms_pass<0, 0>(xp, d, k, m, two_eta, e, eta_e, c, w, r, phi);
}

}  // namespace

RanParams RanParams::paper() { return RanParams{}; }

RanParams RanParams::teach() {
  // Every value is explained, with the measurement behind it, in
  // learn/README.md ("The teach preset").
  RanParams p;
  // Platt's joint test with a small error gate: a scene farther than eps
  // from every centre gets a unit unless the network already answers it
  // within e_min (the error's norm; 5 % of the maximum wheel speed).
  p.allocation = Allocation::error_and_distance;
  p.criterion = Criterion::error_norm;
  p.e_min = 0.05;
  p.eps_max = 0.8;
  p.eps_min = 0.8;
  p.width_rule = WidthRule::shared;
  p.width = 1.2;
  p.adapt_centres = false;
  p.linear = true;
  p.eta = 0.02;
  p.select_distance = 0.02;
  p.keep_samples = 20000;
  p.ridge_lambda = 0.001;
  return p;
}

common::Result<RanParams> RanParams::preset(std::string_view name) {
  if (name == "paper") return paper();
  if (name == "platt") return platt();
  if (name == "teach") return teach();
  return fail("bad_param", "unknown preset '" + std::string(name) + "' (known: paper, platt, teach)");
}

RanParams RanParams::platt() {
  RanParams p;
  p.criterion = Criterion::error_norm;
  return p;
}

std::string_view to_string(Criterion criterion) noexcept {
  return criterion == Criterion::every_output ? "every_output" : "error_norm";
}

std::string_view to_string(Update update) noexcept { return update == Update::lms ? "lms" : "ekf"; }

std::string_view to_string(Allocation allocation) noexcept {
  return allocation == Allocation::error_and_distance ? "error_and_distance" : "distance";
}

std::string_view to_string(WidthRule rule) noexcept { return rule == WidthRule::nearest ? "nearest" : "shared"; }

std::string_view to_string(Metric metric) noexcept {
  return metric == Metric::normalised ? "normalised" : "input_std";
}

common::Result<void> RanParams::set(std::string_view name, double value) {
  auto bad = [&](std::string_view why) {
    return fail("bad_param", "parameter " + std::string(name) + "=" + num(value) + ": " + std::string(why));
  };
  if (!finite(value)) return bad("must be a finite number");
  RanParams next = *this;
  auto as_flag = [&](std::uint32_t& out, std::uint32_t limit) -> bool {
    if (value < 0 || value > limit || value != std::floor(value)) return false;
    out = static_cast<std::uint32_t>(value);
    return true;
  };
  if (name == "eps_min") next.eps_min = value;
  else if (name == "eps_max") next.eps_max = value;
  else if (name == "gamma") next.gamma = value;
  else if (name == "eta") next.eta = value;
  else if (name == "kd") next.kd = value;
  else if (name == "e_min") next.e_min = value;
  else if (name == "prune_threshold") next.prune_threshold = value;
  else if (name == "ekf_r") next.ekf_r = value;
  else if (name == "ekf_p0") next.ekf_p0 = value;
  else if (name == "ekf_q") next.ekf_q = value;
  else if (name == "width") next.width = value;
  else if (name == "metric_floor") next.metric_floor = value;
  else if (name == "metric_prior_n") next.metric_prior_n = value;
  else if (name == "select_distance") next.select_distance = value;
  else if (name == "select_error") next.select_error = value;
  else if (name == "ridge_lambda") next.ridge_lambda = value;
  else if (name == "keep_samples") {
    if (value < 0 || value > 10000000.0 || value != std::floor(value)) return bad("must be an integer in [0, 10000000]");
    next.keep_samples = static_cast<std::uint32_t>(value);
  } else if (name == "allocation") {
    std::uint32_t a = 0;
    if (!as_flag(a, 1)) return bad("must be 0 (error_and_distance) or 1 (distance)");
    next.allocation = a == 0 ? Allocation::error_and_distance : Allocation::distance;
  } else if (name == "width_rule") {
    std::uint32_t a = 0;
    if (!as_flag(a, 1)) return bad("must be 0 (nearest) or 1 (shared)");
    next.width_rule = a == 0 ? WidthRule::nearest : WidthRule::shared;
  } else if (name == "metric") {
    std::uint32_t a = 0;
    if (!as_flag(a, 1)) return bad("must be 0 (normalised) or 1 (input_std)");
    next.metric = a == 0 ? Metric::normalised : Metric::input_std;
  } else if (name == "adapt_centres" || name == "linear" || name == "refit_width") {
    std::uint32_t f = 0;
    if (!as_flag(f, 1)) return bad("must be 0 or 1");
    (name == "adapt_centres" ? next.adapt_centres : name == "linear" ? next.linear : next.refit_width) = f == 1;
  } else if (name == "prune_window") {
    std::uint32_t w = 0;
    if (value < 1 || value > 4294967295.0 || value != std::floor(value)) return bad("must be an integer >= 1");
    w = static_cast<std::uint32_t>(value);
    next.prune_window = w;
  } else if (name == "criterion") {
    std::uint32_t c = 0;
    if (!as_flag(c, 1)) return bad("must be 0 (every_output) or 1 (error_norm)");
    next.criterion = c == 0 ? Criterion::every_output : Criterion::error_norm;
  } else if (name == "update") {
    std::uint32_t u = 0;
    if (!as_flag(u, 1)) return bad("must be 0 (lms) or 1 (ekf)");
    next.update = u == 0 ? Update::lms : Update::ekf;
  } else if (name == "prune") {
    std::uint32_t f = 0;
    if (!as_flag(f, 1)) return bad("must be 0 or 1");
    next.prune = f == 1;
  } else {
    return fail("bad_param",
                "unknown parameter '" + std::string(name) +
                    "' (known: eps_min eps_max gamma eta kd e_min criterion update prune "
                    "prune_threshold prune_window ekf_r ekf_p0 ekf_q allocation width_rule width metric "
                    "metric_floor metric_prior_n adapt_centres linear select_distance select_error keep_samples "
                    "ridge_lambda refit_width)");
  }
  // Only this value's own range here: constraints between parameters
  // (eps_max >= eps_min, the teach options' companions) are validate()'s, run
  // once all values are set, so the order of a config's keys cannot matter.
  if (auto ok = next.validate_fields(); !ok) return bad(ok.error().message);
  *this = next;
  return {};
}

common::Result<void> RanParams::set(std::string_view name, std::string_view value) {
  if (name == "criterion" && (value == "every_output" || value == "error_norm")) {
    return set(name, value == "every_output" ? 0.0 : 1.0);
  }
  if (name == "update" && (value == "lms" || value == "ekf")) return set(name, value == "lms" ? 0.0 : 1.0);
  const bool flag = name == "prune" || name == "adapt_centres" || name == "linear" || name == "refit_width";
  if (flag && (value == "true" || value == "false")) return set(name, value == "true" ? 1.0 : 0.0);
  if (name == "allocation" && (value == "error_and_distance" || value == "distance")) {
    return set(name, value == "distance" ? 1.0 : 0.0);
  }
  if (name == "width_rule" && (value == "nearest" || value == "shared")) return set(name, value == "shared" ? 1.0 : 0.0);
  if (name == "metric" && (value == "normalised" || value == "input_std")) {
    return set(name, value == "input_std" ? 1.0 : 0.0);
  }
  double v = 0;
  const char* first = value.data();
  const char* last = value.data() + value.size();
  auto r = std::from_chars(first, last, v);
  if (value.empty() || r.ec != std::errc() || r.ptr != last) {
    return fail("bad_param", "parameter " + std::string(name) + "='" + std::string(value) + "': not a number");
  }
  return set(name, v);
}

bool RanParams::teach_options() const noexcept {
  return allocation != Allocation::error_and_distance || width_rule != WidthRule::nearest ||
         metric != Metric::normalised || !adapt_centres || linear || select_distance > 0 || select_error > 0 ||
         keep_samples > 0 || refit_width;
}

common::Result<void> RanParams::validate() const {
  auto bad = [](std::string what) { return fail("bad_param", std::move(what)); };
  if (auto f = validate_fields(); !f) return f;
  if (!(eps_max >= eps_min)) return bad("eps_max must be >= eps_min");
  if (teach_options() && (update != Update::lms || prune)) {
    return bad("the teach options (allocation, width_rule, metric, adapt_centres, linear, select_*, keep_samples, "
               "refit_width) work with update = lms and prune = false only");
  }
  if (refit_width && (width_rule != WidthRule::shared || keep_samples == 0)) {
    return bad("refit_width needs width_rule = shared and keep_samples > 0");
  }
  return {};
}

common::Result<void> RanParams::validate_fields() const {
  auto bad = [](std::string what) { return fail("bad_param", std::move(what)); };
  const double all[] = {eps_min, eps_max, gamma,        eta,          kd,          e_min,          prune_threshold,
                        ekf_r,   ekf_p0,  ekf_q,        width,        metric_floor, metric_prior_n, select_distance,
                        select_error, ridge_lambda};
  for (double v : all) {
    if (!finite(v)) return bad("every parameter must be finite");
  }
  if (!(eps_min > 0)) return bad("eps_min must be > 0");
  if (!(eps_max > 0)) return bad("eps_max must be > 0");
  if (!(gamma > 0 && gamma < 1)) return bad("gamma must be in (0, 1)");
  if (!(eta > 0)) return bad("eta must be > 0");
  if (!(kd > 0)) return bad("kd must be > 0");
  if (!(e_min >= 0)) return bad("e_min must be >= 0");
  if (!(prune_threshold >= 0 && prune_threshold <= 1)) return bad("prune_threshold must be in [0, 1]");
  if (prune_window < 1) return bad("prune_window must be >= 1");
  if (!(ekf_r > 0)) return bad("ekf_r must be > 0");
  if (!(ekf_p0 > 0)) return bad("ekf_p0 must be > 0");
  if (!(ekf_q >= 0)) return bad("ekf_q must be >= 0");
  if (criterion != Criterion::every_output && criterion != Criterion::error_norm) return bad("bad criterion");
  if (update != Update::lms && update != Update::ekf) return bad("bad update");
  if (!(width > 0)) return bad("width must be > 0");
  if (!(metric_floor > 0)) return bad("metric_floor must be > 0");
  if (!(metric_prior_n >= 0)) return bad("metric_prior_n must be >= 0");
  if (!(select_distance >= 0)) return bad("select_distance must be >= 0");
  if (!(select_error >= 0)) return bad("select_error must be >= 0");
  if (!(ridge_lambda > 0)) return bad("ridge_lambda must be > 0");
  return {};
}

Ran::Ran(std::size_t input_dim, std::size_t output_dim, RanParams params)
    : input_dim_(input_dim), output_dim_(output_dim), params_(params) {
  assert(input_dim >= 1 && output_dim >= 1);
  assert(params.validate().ok());
  bias_.assign(output_dim_, 0.0);
  error_.assign(output_dim_, 0.0);
  pending_x_.assign(input_dim_, 0.0);
  pending_e_.assign(output_dim_, 0.0);
  pending_eta_e_.assign(output_dim_, 0.0);
  out_scratch_.assign(output_dim_, 0.0);
  if (params_.update == Update::ekf) covariance_.assign(output_dim_ * output_dim_, 0.0);
  // A fresh network's bias block of P: set at observation 0 (README).
  for (std::size_t j = 0; j < output_dim_ && params_.update == Update::ekf; ++j) {
    covariance_[j * output_dim_ + j] = params_.ekf_p0;
  }
  if (params_.linear) linear_.assign(output_dim_ * input_dim_, 0.0);
  if (params_.metric == Metric::input_std) {
    input_mean_.assign(input_dim_, 0.0);
    input_m2_.assign(input_dim_, 0.0);
  }
  inv_scale_.assign(input_dim_, 1.0);
  refresh_metric();
  // The ring is sized once, so keeping a sample never allocates in the loop.
  samples_.assign(static_cast<std::size_t>(params_.keep_samples) * (input_dim_ + output_dim_), 0.0);
}

common::Result<Ran> Ran::from_state(const RanParams& params, RanState s) {
  if (auto ok = params.validate(); !ok) return ok.error();
  const std::size_t d = s.input_dim;
  const std::size_t k = s.output_dim;
  if (d < 1 || k < 1) return fail("bad_model", "input_dim and output_dim must be >= 1");
  if (s.widths.size() > (std::numeric_limits<std::size_t>::max() / 8) / (d + k + 1)) {
    return fail("bad_model", "unit count too large");
  }
  const std::size_t m = s.widths.size();
  auto size_err = [](const char* field, std::size_t got, std::size_t want) {
    return fail("bad_model", std::string(field) + " has " + std::to_string(got) + " values, expected " +
                                 std::to_string(want));
  };
  if (s.centres.size() != m * d) return size_err("centres", s.centres.size(), m * d);
  if (s.weights.size() != m * k) return size_err("weights", s.weights.size(), m * k);
  if (s.bias.size() != k) return size_err("bias", s.bias.size(), k);
  if (params.prune) {
    if (s.prune_counters.size() != m) return size_err("prune_counters", s.prune_counters.size(), m);
  } else if (!s.prune_counters.empty()) {
    return fail("bad_model", "prune_counters present but pruning is off");
  }
  const std::size_t p = k + m * (k + d);
  if (params.update == Update::ekf) {
    if (p > 100000) return fail("bad_model", "EKF covariance too large");
    if (s.covariance.size() != p * p) return size_err("covariance", s.covariance.size(), p * p);
  } else if (!s.covariance.empty()) {
    return fail("bad_model", "covariance present but the update is not ekf");
  }
  auto all_finite = [](const std::vector<double>& v, const char* field) -> common::Result<void> {
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i])) {
        return fail("bad_model", std::string(field) + "[" + std::to_string(i) + "] is not finite");
      }
    }
    return {};
  };
  for (auto [v, f] : {std::pair{&s.centres, "centres"}, {&s.widths, "widths"}, {&s.weights, "weights"},
                      {&s.bias, "bias"}, {&s.covariance, "covariance"}}) {
    if (auto ok = all_finite(*v, f); !ok) return ok.error();
  }
  for (std::size_t i = 0; i < m; ++i) {
    if (!(s.widths[i] > 0)) return fail("bad_model", "widths[" + std::to_string(i) + "] must be > 0");
    const double r = 1.0 / (s.widths[i] * s.widths[i]);
    if (!std::isfinite(r)) return fail("bad_model", "widths[" + std::to_string(i) + "] is too small");
  }
  if (s.observations == 0 && m != 0) return fail("bad_model", "observations is 0 but the network has units");
  for (std::size_t i = 0; i < s.prune_counters.size(); ++i) {
    if (s.prune_counters[i] >= params.prune_window) {
      return fail("bad_model", "prune_counters[" + std::to_string(i) + "] reaches prune_window");
    }
  }

  if (params.linear) {
    if (s.linear.size() != k * d) return size_err("linear", s.linear.size(), k * d);
  } else if (!s.linear.empty()) {
    return fail("bad_model", "linear present but params.linear is off");
  }
  if (params.metric == Metric::input_std) {
    if (s.input_mean.size() != d) return size_err("input_mean", s.input_mean.size(), d);
    if (s.input_m2.size() != d) return size_err("input_m2", s.input_m2.size(), d);
  } else if (!s.input_mean.empty() || !s.input_m2.empty()) {
    return fail("bad_model", "input_mean/input_m2 present but metric is normalised");
  }
  if (!s.last_selected.empty() && s.last_selected.size() != d) {
    return size_err("last_selected", s.last_selected.size(), d);
  }
  if (s.samples.size() % (d + k) != 0 || s.samples.size() / (d + k) > params.keep_samples) {
    return fail("bad_model", "samples has " + std::to_string(s.samples.size()) + " values: not a whole number of " +
                                 std::to_string(d + k) + "-value samples up to keep_samples = " +
                                 std::to_string(params.keep_samples));
  }
  if (s.selected > s.observations) return fail("bad_model", "selected exceeds observations");
  for (auto [v, f] : {std::pair{&s.linear, "linear"}, {&s.last_selected, "last_selected"},
                      {&s.input_mean, "input_mean"}, {&s.input_m2, "input_m2"}, {&s.samples, "samples"}}) {
    if (auto ok = all_finite(*v, f); !ok) return ok.error();
  }
  for (double v : s.input_m2) {
    if (v < 0) return fail("bad_model", "input_m2 must be >= 0");
  }

  Ran net(d, k, params);
  net.observations_ = s.observations;
  net.linear_ = std::move(s.linear);
  net.selected_ = s.selected;
  net.last_selected_ = std::move(s.last_selected);
  if (params.metric == Metric::input_std) {
    net.input_mean_ = std::move(s.input_mean);
    net.input_m2_ = std::move(s.input_m2);
  }
  net.refresh_metric();
  {
    const std::size_t n = s.samples.size() / (d + k);
    std::copy(s.samples.begin(), s.samples.end(), net.samples_.begin());
    net.samples_count_ = n;
    net.samples_head_ = params.keep_samples == 0 ? 0 : n % params.keep_samples;
  }
  net.gamma_power_ = gamma_power_for(params, s.observations);
  net.centres_ = std::move(s.centres);
  net.widths_ = std::move(s.widths);
  net.weights_ = std::move(s.weights);
  net.bias_ = std::move(s.bias);
  net.prune_counters_ = std::move(s.prune_counters);
  if (params.update == Update::ekf) net.covariance_ = std::move(s.covariance);
  net.inv_width2_.resize(m);
  for (std::size_t i = 0; i < m; ++i) net.inv_width2_[i] = 1.0 / (net.widths_[i] * net.widths_[i]);
  net.phi_.resize(m);
  return net;
}

RanState Ran::state() const {
  apply_pending_lms();
  RanState s;
  s.input_dim = input_dim_;
  s.output_dim = output_dim_;
  s.observations = observations_;
  s.centres = centres_;
  s.widths = widths_;
  s.weights = weights_;
  s.bias = bias_;
  s.prune_counters = prune_counters_;
  s.covariance = covariance_;
  s.linear = linear_;
  s.selected = selected_;
  s.last_selected = last_selected_;
  s.input_mean = input_mean_;
  s.input_m2 = input_m2_;
  // Oldest first: when the ring is full the oldest sits at the write head.
  const std::size_t w = input_dim_ + output_dim_;
  s.samples.reserve(samples_count_ * w);
  for (std::size_t i = 0; i < samples_count_; ++i) {
    const double* sample = kept_sample(i);
    s.samples.insert(s.samples.end(), sample, sample + w);
  }
  return s;
}

void Ran::reserve(std::size_t units) {
  centres_.reserve(units * input_dim_);
  widths_.reserve(units);
  inv_width2_.reserve(units);
  weights_.reserve(units * output_dim_);
  phi_.reserve(units);
  if (params_.prune) prune_counters_.reserve(units);
}

double Ran::distance_threshold(std::uint64_t n) const noexcept {
  return std::max(params_.eps_max * gamma_power_for(params_, n), params_.eps_min);
}

void Ran::predict(std::span<const double> x, std::span<double> y) const noexcept {
  assert(x.size() == input_dim_ && y.size() == output_dim_);
  if (teach_path()) {
    for (std::size_t j = 0; j < output_dim_; ++j) y[j] = bias_[j];
    (void)forward_teach(x, y.data(), nullptr);
    return;
  }
  for (std::size_t j = 0; j < output_dim_; ++j) y[j] = bias_[j];
  (void)forward_paper(x.data(), nullptr, y.data());
}

double Ran::forward_paper(const double* x, double* phi, double* s) const noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  double* c = centres_.data();
  double* w = weights_.data();
  const double* r = inv_width2_.data();
  if (kernel() == Kernel::vectorised) {
    if (lms_pending_) {
      // lms_step defers only with the vectorised kernel and K = 2.
      lms_pending_ = false;
      const detail::LmsUpdate pending{pending_x_.data(), pending_e_.data(), pending_eta_e_.data(),
                                      2.0 * params_.eta, phi_.data()};
      return forward_fused(x, d, m, c, w, r, pending, phi, s);
    }
    return forward_vectorised(x, nullptr, d, k, m, c, w, r, phi, s);
  }
  apply_pending_lms();  // the kernel was switched since the step
  if (phi == nullptr) {
    if (d == 8 && k == 2) return forward_pass<8, 2, false>(x, d, k, m, c, w, r, nullptr, s);
    if (d == 7 && k == 2) return forward_pass<7, 2, false>(x, d, k, m, c, w, r, nullptr, s);
    if (d == 9 && k == 2) return forward_pass<9, 2, false>(x, d, k, m, c, w, r, nullptr, s);
    if (k == 2) return forward_pass<0, 2, false>(x, d, k, m, c, w, r, nullptr, s);
    if (k == 1) return forward_pass<0, 1, false>(x, d, k, m, c, w, r, nullptr, s);
    return forward_pass<0, 0, false>(x, d, k, m, c, w, r, nullptr, s);
  }
  if (d == 8 && k == 2) return forward_pass<8, 2>(x, d, k, m, c, w, r, phi, s);
  if (d == 7 && k == 2) return forward_pass<7, 2>(x, d, k, m, c, w, r, phi, s);
  if (d == 9 && k == 2) return forward_pass<9, 2>(x, d, k, m, c, w, r, phi, s);
  if (k == 2) return forward_pass<0, 2>(x, d, k, m, c, w, r, phi, s);
  if (k == 1) return forward_pass<0, 1>(x, d, k, m, c, w, r, phi, s);
  return forward_pass<0, 0>(x, d, k, m, c, w, r, phi, s);
}

void Ran::apply_pending_lms() const noexcept {
  if (!lms_pending_) return;
  lms_pending_ = false;
  lms_any(pending_x_.data(), input_dim_, output_dim_, units(), 2.0 * params_.eta, pending_e_.data(),
          pending_eta_e_.data(), centres_.data(), weights_.data(), inv_width2_.data(), phi_.data());
}

bool Ran::begin_observation(std::span<const double> y, std::span<double> prediction) noexcept {
  if (observations_ != 0) return false;
  // predict(x) before this call: the bias of a fresh network, no units.
  for (std::size_t j = 0; j < output_dim_ && !prediction.empty(); ++j) prediction[j] = bias_[j];
  for (std::size_t j = 0; j < output_dim_; ++j) bias_[j] = y[j];
  return true;
}

bool Ran::error_is_novel() const noexcept {
  if (params_.criterion == Criterion::every_output) {
    bool novel = true;
    for (std::size_t j = 0; j < output_dim_; ++j) novel = novel && std::fabs(error_[j]) > params_.e_min;
    return novel;
  }
  double e2 = 0.0;
  for (std::size_t j = 0; j < output_dim_; ++j) e2 += error_[j] * error_[j];
  return std::sqrt(e2) > params_.e_min;
}

StepInfo Ran::learn(std::span<const double> x, std::span<const double> y) noexcept {
  return learn(x, y, std::span<double>());
}

namespace {
// One NaN would spread through every parameter it touches: such an
// observation is refused whole.
bool finite_observation(std::span<const double> x, std::span<const double> y) noexcept {
  bool finite = true;
  for (double v : x) finite &= std::isfinite(v);
  for (double v : y) finite &= std::isfinite(v);
  return finite;
}

StepInfo rejected_step(std::size_t units) noexcept {
  StepInfo rejected;
  rejected.rejected = true;
  rejected.units = units;
  return rejected;
}
}  // namespace

StepInfo Ran::learn_companion(std::span<const double> x, std::span<const double> y) noexcept {
  // Without a selection gate a companion is an ordinary observation.
  if (!(params_.select_distance > 0 || params_.select_error > 0)) return learn(x, y);
  assert(x.size() == input_dim_ && y.size() == output_dim_);
  if (!finite_observation(x, y)) return rejected_step(units());
  return learn_teach(x, y, std::span<double>(), /*companion=*/true);
}

StepInfo Ran::learn(std::span<const double> x, std::span<const double> y, std::span<double> prediction) noexcept {
  assert(x.size() == input_dim_ && y.size() == output_dim_);
  assert(prediction.empty() || prediction.size() == output_dim_);
  if (!finite_observation(x, y)) {
    if (!prediction.empty()) predict(x, prediction);
    return rejected_step(units());
  }
  if (teach_path()) return learn_teach(x, y, prediction);
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const double eps = std::max(params_.eps_max * gamma_power_, params_.eps_min);

  const bool first = begin_observation(y, prediction);

  // Forward pass (1)-(2), keeping Phi_k for the update and the nearest centre.
  double* s = error_.data();
  for (std::size_t j = 0; j < k; ++j) s[j] = bias_[j];
  // (With a deferred LMS step of the previous observation, it is applied
  // first, unit by unit, inside this pass.)
  const double nearest_d2 = forward_paper(x.data(), phi_.data(), s);
  if (params_.prune) update_prune_counters();
  // error_ now holds s_j; turn it into e_j = y_j - s_j.
  if (!prediction.empty() && !first) {
    for (std::size_t j = 0; j < k; ++j) prediction[j] = s[j];
  }
  for (std::size_t j = 0; j < k; ++j) error_[j] = y[j] - s[j];

  const bool novel_error = error_is_novel();
  const double nearest = std::sqrt(nearest_d2);  // +inf without units

  StepInfo info;
  if (novel_error && nearest > eps) {
    const double width = m == 0 ? params_.kd * eps : params_.kd * nearest;
    allocate_unit(x, width);
    info.allocated = true;
  } else if (params_.update == Update::lms) {
    lms_step(x);
  } else {
    ekf_step(x);
  }
  if (params_.prune) info.pruned = prune_units();

  ++observations_;
  ++selected_;
  if (params_.eps_max * gamma_power_ > params_.eps_min) gamma_power_ *= params_.gamma;
  info.units = units();
  return info;
}

void Ran::allocate_unit(std::span<const double> x, double width) noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t p_old = ekf_dim();
  centres_.insert(centres_.end(), x.begin(), x.end());
  widths_.push_back(width);
  inv_width2_.push_back(1.0 / (width * width));
  weights_.insert(weights_.end(), error_.begin(), error_.end());
  phi_.push_back(0.0);
  if (params_.prune) prune_counters_.push_back(0);
  if (params_.update == Update::ekf) {
    // P grows to diag(P, p0 I): the new unit's block is appended at the end.
    const std::size_t p_new = p_old + k + d;
    std::vector<double> grown(p_new * p_new, 0.0);
    for (std::size_t a = 0; a < p_old; ++a) {
      std::copy_n(covariance_.data() + a * p_old, p_old, grown.data() + a * p_new);
    }
    for (std::size_t a = p_old; a < p_new; ++a) grown[a * p_new + a] = params_.ekf_p0;
    covariance_ = std::move(grown);
  }
}

void Ran::lms_step(std::span<const double> x) noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const double eta = params_.eta;
  const double two_eta = 2.0 * eta;
  // eta * e_j, shared by every weight update (4).
  double* eta_e = out_scratch_.data();
  for (std::size_t j = 0; j < k; ++j) eta_e[j] = eta * error_[j];
  // The bias (K values) at once; it is not read by the units' update.
  for (std::size_t j = 0; j < k; ++j) bias_[j] += eta_e[j];
  if (kernel() == Kernel::vectorised && k == 2 && m > 0) {
    // Deferred into the next forward pass (README "The fused LMS step"):
    // keep what the step needs; phi_ keeps this observation's Phi_k until
    // that pass has read them.
    std::copy(x.begin(), x.end(), pending_x_.begin());
    std::copy_n(error_.data(), k, pending_e_.begin());
    std::copy_n(eta_e, k, pending_eta_e_.begin());
    lms_pending_ = true;
    return;
  }
  lms_any(x.data(), d, k, m, two_eta, error_.data(), eta_e, centres_.data(), weights_.data(), inv_width2_.data(),
          phi_.data());
}

void Ran::ekf_step(std::span<const double> x) noexcept {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const auto p = static_cast<Eigen::Index>(ekf_dim());
  const auto kk = static_cast<Eigen::Index>(k);
  // Scratch: B (K x p), PBt (p x K), gain (p x K).
  ekf_scratch_.resize(static_cast<std::size_t>(3 * p * kk));
  Eigen::Map<Mat> b(ekf_scratch_.data(), kk, p);
  Eigen::Map<Mat> pbt(ekf_scratch_.data() + p * kk, p, kk);
  Eigen::Map<Mat> gain(ekf_scratch_.data() + 2 * p * kk, p, kk);
  Eigen::Map<Mat> cov(covariance_.data(), p, p);

  // Jacobian of s with respect to theta = [bias, (w_k, u_k) for each unit].
  b.setZero();
  for (std::size_t j = 0; j < k; ++j) b(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(j)) = 1.0;
  for (std::size_t u = 0; u < m; ++u) {
    const auto base = static_cast<Eigen::Index>(k + u * (k + d));
    const double* c = centres_.data() + u * d;
    const double* w = weights_.data() + u * k;
    for (std::size_t j = 0; j < k; ++j) {
      const auto row = static_cast<Eigen::Index>(j);
      b(row, base + row) = phi_[u];
      const double scale = 2.0 * w[j] * phi_[u] * inv_width2_[u];
      for (std::size_t i = 0; i < d; ++i) {
        b(row, base + kk + static_cast<Eigen::Index>(i)) = scale * (x[i] - c[i]);
      }
    }
  }
  pbt.noalias() = cov * b.transpose();
  Mat innovation = b * pbt;
  innovation.diagonal().array() += params_.ekf_r;
  // gain = PBt * S^-1, S symmetric positive definite.
  gain.noalias() = innovation.llt().solve(pbt.transpose()).transpose();

  Eigen::Map<const Eigen::VectorXd> e(error_.data(), kk);
  Eigen::VectorXd delta = gain * e;
  for (std::size_t j = 0; j < k; ++j) bias_[j] += delta(static_cast<Eigen::Index>(j));
  for (std::size_t u = 0; u < m; ++u) {
    const auto base = static_cast<Eigen::Index>(k + u * (k + d));
    double* c = centres_.data() + u * d;
    double* w = weights_.data() + u * k;
    for (std::size_t j = 0; j < k; ++j) w[j] += delta(base + static_cast<Eigen::Index>(j));
    for (std::size_t i = 0; i < d; ++i) c[i] += delta(base + kk + static_cast<Eigen::Index>(i));
  }
  // P <- (I - G B) P + Q I, using B P = (P B^T)^T for symmetric P.
  cov.noalias() -= gain * pbt.transpose();
  cov.diagonal().array() += params_.ekf_q;
}

void Ran::update_prune_counters() noexcept {
  // Contributions o_kj = |w_jk Phi_k| of the units that exist before this
  // observation's step, from the same values that formed s_j.
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const double* w = weights_.data();
  const double* phi = phi_.data();
  double* max_o = out_scratch_.data();
  for (std::size_t j = 0; j < k; ++j) max_o[j] = 0.0;
  for (std::size_t u = 0; u < m; ++u) {
    for (std::size_t j = 0; j < k; ++j) max_o[j] = std::max(max_o[j], std::fabs(w[u * k + j] * phi[u]));
  }
  // The threshold per output, delta * max_l o_lj, once.
  for (std::size_t j = 0; j < k; ++j) max_o[j] *= params_.prune_threshold;
  std::uint32_t* counters = prune_counters_.data();
  for (std::size_t u = 0; u < m; ++u) {
    bool small = true;
    for (std::size_t j = 0; j < k; ++j) small &= std::fabs(w[u * k + j] * phi[u]) < max_o[j];
    counters[u] = small ? counters[u] + 1 : 0;
  }
}

std::size_t Ran::prune_units() noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const std::size_t window = params_.prune_window;
  std::size_t removed = 0;
  for (std::size_t u = 0; u < m; ++u) removed += prune_counters_[u] >= window ? 1 : 0;
  if (removed == 0) return 0;
  apply_pending_lms();  // the compaction moves centres and weights (and phi_ shrinks)
  if (params_.update == Update::ekf) {
    // Keep the rows and columns of the bias block and of surviving units.
    const std::size_t p_old = ekf_dim();
    std::vector<std::size_t> keep;
    keep.reserve(p_old);
    for (std::size_t j = 0; j < k; ++j) keep.push_back(j);
    for (std::size_t u = 0; u < m; ++u) {
      if (prune_counters_[u] >= window) continue;
      for (std::size_t a = 0; a < k + d; ++a) keep.push_back(k + u * (k + d) + a);
    }
    const std::size_t p_new = keep.size();
    std::vector<double> shrunk(p_new * p_new);
    for (std::size_t a = 0; a < p_new; ++a) {
      for (std::size_t b = 0; b < p_new; ++b) shrunk[a * p_new + b] = covariance_[keep[a] * p_old + keep[b]];
    }
    covariance_ = std::move(shrunk);
  }
  // Stable in-place compaction: surviving units keep their order.
  std::size_t out = 0;
  for (std::size_t u = 0; u < m; ++u) {
    if (prune_counters_[u] >= window) continue;
    if (out != u) {
      std::copy_n(centres_.data() + u * d, d, centres_.data() + out * d);
      std::copy_n(weights_.data() + u * k, k, weights_.data() + out * k);
      widths_[out] = widths_[u];
      inv_width2_[out] = inv_width2_[u];
      prune_counters_[out] = prune_counters_[u];
    }
    ++out;
  }
  centres_.resize(out * d);
  weights_.resize(out * k);
  widths_.resize(out);
  inv_width2_.resize(out);
  prune_counters_.resize(out);
  phi_.resize(out);
  return removed;
}


// ---- The teach options (learn/README.md, "The teach options") ----
// A separate path, so that the paper's arithmetic above stays exactly as
// specified whatever is added here.

bool Ran::teach_path() const noexcept { return params_.teach_options(); }

void Ran::refresh_metric() noexcept {
  if (params_.metric != Metric::input_std) return;
  // Variance with a prior: metric_prior_n observations of the variance of a
  // uniform input on [-1, 1], so the first observations (variance ~0) do not
  // make every input look infinitely far away.
  const double n = static_cast<double>(observations_);
  const double prior = params_.metric_prior_n;
  for (std::size_t i = 0; i < input_dim_; ++i) {
    const double var = (prior * (1.0 / 3.0) + input_m2_[i]) / (prior + n > 0 ? prior + n : 1.0);
    const double sd = std::max(std::sqrt(var), params_.metric_floor);
    inv_scale_[i] = 1.0 / sd;
  }
}

void Ran::input_scale(std::span<double> out) const noexcept {
  for (std::size_t i = 0; i < input_dim_ && i < out.size(); ++i) out[i] = 1.0 / inv_scale_[i];
}

double Ran::metric_distance2(std::span<const double> x, const double* c) const noexcept {
  double d2 = 0.0;
  for (std::size_t i = 0; i < input_dim_; ++i) {
    const double diff = (x[i] - c[i]) * inv_scale_[i];
    d2 += diff * diff;
  }
  return d2;
}

double Ran::forward_teach(std::span<const double> x, double* s, double* phi) const noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  if (params_.linear) {
    for (std::size_t j = 0; j < k; ++j) {
      const double* l = linear_.data() + j * d;
      double acc = 0.0;
      for (std::size_t i = 0; i < d; ++i) acc += l[i] * x[i];
      s[j] += acc;
    }
  }
  const std::size_t m = units();
  apply_pending_lms();  // none on this path (its LMS is never deferred); cheap to make sure
  if (kernel() == Kernel::vectorised) {
    const double* scale = params_.metric == Metric::normalised ? nullptr : inv_scale_.data();
    return forward_vectorised(x.data(), scale, d, k, m, centres_.data(), weights_.data(), inv_width2_.data(), phi, s);
  }
  double nearest_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t u = 0; u < m; ++u) {
    const double d2 = metric_distance2(x, centres_.data() + u * d);
    nearest_d2 = d2 < nearest_d2 ? d2 : nearest_d2;
    const double ph = std::exp(-(d2 * inv_width2_[u]));
    if (phi != nullptr) phi[u] = ph;
    const double* w = weights_.data() + u * k;
    for (std::size_t j = 0; j < k; ++j) s[j] += w[j] * ph;
  }
  return nearest_d2;
}

void Ran::keep_sample(std::span<const double> x, std::span<const double> y) noexcept {
  const std::size_t cap = params_.keep_samples;
  if (cap == 0) return;
  const std::size_t w = input_dim_ + output_dim_;
  double* slot = samples_.data() + samples_head_ * w;
  std::copy(x.begin(), x.end(), slot);
  std::copy(y.begin(), y.end(), slot + input_dim_);
  samples_head_ = (samples_head_ + 1) % cap;
  samples_count_ = std::min(samples_count_ + 1, cap);
}

std::size_t Ran::kept_samples() const noexcept { return samples_count_; }

const double* Ran::kept_sample(std::size_t i) const noexcept {
  // Oldest first: when the ring is full the oldest sits at the write head.
  const std::size_t cap = params_.keep_samples;
  const std::size_t first = samples_count_ == cap ? samples_head_ : 0;
  return samples_.data() + ((first + i) % cap) * (input_dim_ + output_dim_);
}

StepInfo Ran::learn_teach(std::span<const double> x, std::span<const double> y, std::span<double> prediction,
                          bool companion) noexcept {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const double eps = std::max(params_.eps_max * gamma_power_, params_.eps_min);
  const bool first = begin_observation(y, prediction);
  double* s = error_.data();
  for (std::size_t j = 0; j < k; ++j) s[j] = bias_[j];
  const double nearest_d2 = forward_teach(x, s, phi_.data());
  if (!prediction.empty() && !first) {
    for (std::size_t j = 0; j < k; ++j) prediction[j] = s[j];
  }
  double e2 = 0.0;
  for (std::size_t j = 0; j < k; ++j) {
    error_[j] = y[j] - s[j];
    e2 += error_[j] * error_[j];
  }

  StepInfo info;
  // Sample selection: at 20 Hz successive inputs are nearly the same; one
  // that is close to the last one that trained, with a small error, adds
  // nothing but weight on where the robot happened to dwell.
  const bool gate = params_.select_distance > 0 || params_.select_error > 0;
  if (gate && !companion && !last_selected_.empty()) {
    const bool near_last = params_.select_distance > 0
                               ? metric_distance2(x, last_selected_.data()) <= params_.select_distance * params_.select_distance
                               : true;
    const bool small_error = params_.select_error > 0 ? std::sqrt(e2) <= params_.select_error : true;
    info.selected = !(near_last && small_error);
  }
  if (info.selected) {
    const bool novel_error = params_.allocation == Allocation::distance || error_is_novel();
    const double nearest = std::sqrt(nearest_d2);
    if (novel_error && nearest > eps) {
      const double width = params_.width_rule == WidthRule::shared ? params_.width
                           : m == 0                              ? params_.kd * eps
                                                                 : params_.kd * nearest;
      allocate_unit(x, width);
      info.allocated = true;
    } else {
      // LMS: eq. (4) for the weights, the same gradient step for the linear
      // term and the bias, eq. (3) for the centres only if asked (in this
      // metric: the derivative carries 1/scale_i^2).
      const double eta = params_.eta;
      for (std::size_t u = 0; u < m; ++u) {
        double* w = weights_.data() + u * k;
        if (params_.adapt_centres) {
          double g = 0.0;
          for (std::size_t j = 0; j < k; ++j) g += w[j] * error_[j];
          const double coef = 2.0 * eta * inv_width2_[u] * phi_[u] * g;
          double* c = centres_.data() + u * d;
          for (std::size_t i = 0; i < d; ++i) c[i] += coef * (x[i] - c[i]) * inv_scale_[i] * inv_scale_[i];
        }
        for (std::size_t j = 0; j < k; ++j) w[j] += eta * error_[j] * phi_[u];
      }
      for (std::size_t j = 0; j < k && params_.linear; ++j) {
        double* l = linear_.data() + j * d;
        for (std::size_t i = 0; i < d; ++i) l[i] += eta * error_[j] * x[i];
      }
      for (std::size_t j = 0; j < k; ++j) bias_[j] += eta * error_[j];
    }
    ++selected_;
    if (gate && !companion) {
      if (last_selected_.size() != d) last_selected_.resize(d);  // once, at the first selected observation
      std::copy(x.begin(), x.end(), last_selected_.begin());
    }
    keep_sample(x, y);
  }

  // The metric's statistics see every observation, trained or not.
  if (params_.metric == Metric::input_std) {
    const double n1 = static_cast<double>(observations_ + 1);
    for (std::size_t i = 0; i < d; ++i) {
      const double delta = x[i] - input_mean_[i];
      input_mean_[i] += delta / n1;
      input_m2_[i] += delta * (x[i] - input_mean_[i]);
    }
  }
  ++observations_;
  refresh_metric();
  if (params_.eps_max * gamma_power_ > params_.eps_min) gamma_power_ *= params_.gamma;
  info.units = units();
  return info;
}

double Ran::fit_output_layer(const std::vector<double>& xs, const std::vector<double>& ys,
                             std::span<const std::size_t> rows, double width, bool apply, double* val_mse,
                             std::span<const std::size_t> val_rows) {
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t m = units();
  const std::size_t p = m + (params_.linear ? d : 0) + 1;
  const double r_shared = width > 0 ? 1.0 / (width * width) : 0.0;
  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p), static_cast<Eigen::Index>(p));
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p), static_cast<Eigen::Index>(k));
  Eigen::VectorXd h(static_cast<Eigen::Index>(p));
  auto features = [&](std::size_t row) {
    std::span<const double> x(xs.data() + row * d, d);
    for (std::size_t u = 0; u < m; ++u) {
      const double d2 = metric_distance2(x, centres_.data() + u * d);
      h(static_cast<Eigen::Index>(u)) = std::exp(-(d2 * (width > 0 ? r_shared : inv_width2_[u])));
    }
    std::size_t at = m;
    if (params_.linear) {
      for (std::size_t i = 0; i < d; ++i) h(static_cast<Eigen::Index>(at++)) = x[i];
    }
    h(static_cast<Eigen::Index>(at)) = 1.0;
  };
  for (std::size_t row : rows) {
    features(row);
    gram.selfadjointView<Eigen::Lower>().rankUpdate(h);
    Eigen::Map<const Eigen::RowVectorXd> y(ys.data() + row * k, static_cast<Eigen::Index>(k));
    rhs.noalias() += h * y;
  }
  // Ridge on unit and linear weights, scaled by the sample count so that
  // lambda means the same for a short and a long session; the bias is free.
  const double penalty = params_.ridge_lambda * static_cast<double>(rows.size());
  for (std::size_t a = 0; a + 1 < p; ++a) gram(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(a)) += penalty;
  const Eigen::MatrixXd sol = gram.selfadjointView<Eigen::Lower>().ldlt().solve(rhs);
  double sse = 0.0;
  if (val_mse != nullptr) {
    for (std::size_t row : val_rows) {
      features(row);
      for (std::size_t j = 0; j < k; ++j) {
        const double e = ys[row * k + j] - h.dot(sol.col(static_cast<Eigen::Index>(j)));
        sse += e * e;
      }
    }
    *val_mse = val_rows.empty() ? 0.0 : sse / static_cast<double>(val_rows.size() * k);
  }
  if (apply && sol.allFinite()) {
    for (std::size_t u = 0; u < m; ++u) {
      for (std::size_t j = 0; j < k; ++j) {
        weights_[u * k + j] = sol(static_cast<Eigen::Index>(u), static_cast<Eigen::Index>(j));
      }
      if (width > 0) {
        widths_[u] = width;
        inv_width2_[u] = r_shared;
      }
    }
    std::size_t at = m;
    if (params_.linear) {
      for (std::size_t i = 0; i < d; ++i, ++at) {
        for (std::size_t j = 0; j < k; ++j) linear_[j * d + i] = sol(static_cast<Eigen::Index>(at), static_cast<Eigen::Index>(j));
      }
    }
    for (std::size_t j = 0; j < k; ++j) bias_[j] = sol(static_cast<Eigen::Index>(at), static_cast<Eigen::Index>(j));
  }
  return sol.allFinite() ? 0.0 : -1.0;
}

common::Result<ConsolidateInfo> Ran::consolidate() {
  if (params_.keep_samples == 0) {
    return fail("no_samples", "consolidation needs kept samples: keep_samples is 0 in this network's parameters");
  }
  if (samples_count_ == 0) return fail("no_samples", "no training samples kept yet: teach first");
  apply_pending_lms();
  const std::size_t d = input_dim_;
  const std::size_t k = output_dim_;
  const std::size_t n = samples_count_;
  std::vector<double> xs(n * d);
  std::vector<double> ys(n * k);
  for (std::size_t r = 0; r < n; ++r) {
    const double* sample = kept_sample(r);
    std::copy_n(sample, d, xs.data() + r * d);
    std::copy_n(sample + d, k, ys.data() + r * k);
  }
  auto rmse = [&]() {
    double sse = 0.0;
    std::vector<double> out(k);
    for (std::size_t r = 0; r < n; ++r) {
      predict(std::span<const double>(xs.data() + r * d, d), out);
      for (std::size_t j = 0; j < k; ++j) sse += (ys[r * k + j] - out[j]) * (ys[r * k + j] - out[j]);
    }
    return std::sqrt(sse / static_cast<double>(n * k));
  };
  ConsolidateInfo info;
  info.samples = n;
  info.rmse_before = rmse();
  std::vector<std::size_t> all(n);
  for (std::size_t r = 0; r < n; ++r) all[r] = r;
  double width = 0.0;
  if (params_.refit_width && units() > 0) {
    // Hold out every 5th sample; the candidate with the lowest hold-out
    // error wins (the first one on a tie), then the fit uses every sample.
    std::vector<std::size_t> train;
    std::vector<std::size_t> val;
    for (std::size_t r = 0; r < n; ++r) (r % 5 == 4 ? val : train).push_back(r);
    const double base = widths_.front();
    double best = std::numeric_limits<double>::infinity();
    width = base;
    if (!val.empty() && !train.empty()) {
      for (double f : {0.6, 0.8, 1.0, 1.25, 1.6}) {
        double mse = 0.0;
        if (fit_output_layer(xs, ys, train, base * f, false, &mse, val) < 0) continue;
        if (mse < best) {
          best = mse;
          width = base * f;
        }
      }
    }
  }
  if (fit_output_layer(xs, ys, all, width, true, nullptr, {}) < 0) {
    return fail("ill_conditioned", "the least-squares refit did not give finite weights; nothing changed");
  }
  info.rmse_after = rmse();
  info.width = params_.width_rule == WidthRule::shared && units() > 0 ? widths_.front() : 0.0;
  return info;
}

}  // namespace learn
