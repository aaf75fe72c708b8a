#include "learn/normalization.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

namespace learn {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Written as (v - c) / h with c = 0.5*(min+max), h = 0.5*(max-min) so the
// range [-1, 1] is the identity bit for bit (c = 0, h = 1).
double to_net(double v, const Range& r) noexcept {
  const double centre = 0.5 * (r.min + r.max);
  const double half = 0.5 * (r.max - r.min);
  return std::clamp((v - centre) / half, -1.0, 1.0);
}

double from_net(double v, const Range& r) noexcept {
  const double centre = 0.5 * (r.min + r.max);
  const double half = 0.5 * (r.max - r.min);
  return std::clamp(centre + half * v, r.min, r.max);
}

// Heading in degrees wrapped to [-180, 180).
double wrap_deg(double deg) noexcept {
  double w = std::fmod(deg + 180.0, 360.0);
  if (w < 0) w += 360.0;
  return w - 180.0;
}

common::Result<void> check_range(const std::string& name, const Range& r) {
  if (!std::isfinite(r.min) || !std::isfinite(r.max) || !(r.min < r.max)) {
    return common::fail("bad_normalization", "channel '" + name + "': range must be finite with min < max");
  }
  return {};
}

}  // namespace

std::string_view to_string(Encoding encoding) noexcept {
  switch (encoding) {
    case Encoding::linear: return "linear";
    case Encoding::angle_raw: return "angle_raw";
    case Encoding::angle_sincos: return "angle_sincos";
  }
  return "linear";
}

Normalization Normalization::identity(std::size_t inputs, std::size_t outputs) {
  Normalization n;
  for (std::size_t i = 0; i < inputs; ++i) {
    auto ok = n.add_input({"in" + std::to_string(i), Encoding::linear, Range{-1.0, 1.0}});
    assert(ok.ok());
  }
  for (std::size_t j = 0; j < outputs; ++j) {
    auto ok = n.add_output({"out" + std::to_string(j), Range{-1.0, 1.0}});
    assert(ok.ok());
  }
  return n;
}

common::Result<void> Normalization::add_input(InputChannel channel) {
  if (channel.name.empty()) return common::fail("bad_normalization", "input channel with an empty name");
  for (const auto& c : inputs_) {
    if (c.name == channel.name) return common::fail("bad_normalization", "duplicate input channel '" + c.name + "'");
  }
  if (channel.encoding == Encoding::linear) {
    if (auto ok = check_range(channel.name, channel.range); !ok) return ok;
  }
  network_inputs_ += channel.encoding == Encoding::angle_sincos ? 2 : 1;
  inputs_.push_back(std::move(channel));
  return {};
}

common::Result<void> Normalization::add_output(OutputChannel channel) {
  if (channel.name.empty()) return common::fail("bad_normalization", "output channel with an empty name");
  for (const auto& c : outputs_) {
    if (c.name == channel.name) return common::fail("bad_normalization", "duplicate output channel '" + c.name + "'");
  }
  if (auto ok = check_range(channel.name, channel.range); !ok) return ok;
  outputs_.push_back(std::move(channel));
  return {};
}

bool Normalization::encode_inputs(std::span<const double> physical, std::span<double> net) const noexcept {
  assert(physical.size() == inputs_.size() && net.size() == network_inputs_);
  bool all_finite = true;
  std::size_t o = 0;
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    const double v = physical[i];
    const bool ok = std::isfinite(v);
    all_finite = all_finite && ok;
    switch (inputs_[i].encoding) {
      case Encoding::linear:
        net[o++] = ok ? to_net(v, inputs_[i].range) : kNaN;
        break;
      case Encoding::angle_raw:
        net[o++] = ok ? wrap_deg(v) / 180.0 : kNaN;
        break;
      case Encoding::angle_sincos: {
        const double rad = ok ? wrap_deg(v) * (std::numbers::pi / 180.0) : kNaN;
        net[o++] = ok ? std::sin(rad) : kNaN;
        net[o++] = ok ? std::cos(rad) : kNaN;
        break;
      }
    }
  }
  return all_finite;
}

bool Normalization::encode_outputs(std::span<const double> physical, std::span<double> net) const noexcept {
  assert(physical.size() == outputs_.size() && net.size() == outputs_.size());
  bool all_finite = true;
  for (std::size_t j = 0; j < outputs_.size(); ++j) {
    const bool ok = std::isfinite(physical[j]);
    all_finite = all_finite && ok;
    net[j] = ok ? to_net(physical[j], outputs_[j].range) : kNaN;
  }
  return all_finite;
}

bool Normalization::decode_outputs(std::span<const double> net, std::span<double> physical) const noexcept {
  assert(physical.size() == outputs_.size() && net.size() == outputs_.size());
  bool all_finite = true;
  for (std::size_t j = 0; j < outputs_.size(); ++j) {
    const bool ok = std::isfinite(net[j]);
    all_finite = all_finite && ok;
    physical[j] = ok ? from_net(net[j], outputs_[j].range) : kNaN;
  }
  return all_finite;
}

}  // namespace learn
