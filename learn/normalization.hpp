#pragma once
// Physical values <-> the network's [-1, 1] space. Part of every model: a
// network is only meaningful with the scaling it was trained with.
// Exact formulas are in learn/README.md ("Normalisation").

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"

namespace learn {

/// A physical interval [min, max], in the channel's own unit (m, rad/s, ...).
struct Range {
  double min = -1.0;  ///< maps to -1
  double max = 1.0;   ///< maps to +1
  friend bool operator==(const Range&, const Range&) = default;
};

/// How one physical input becomes network inputs.
enum class Encoding {
  linear,        ///< (v - centre) / half_width, clamped to [-1, 1]; one network input
  angle_raw,     ///< heading in degrees wrapped to [-180, 180), divided by 180 (the paper's raw compass)
  angle_sincos,  ///< heading in degrees -> two network inputs sin(h), cos(h); no jump at +-180
};

/// Text name of an encoding ("linear", "angle_raw", "angle_sincos").
std::string_view to_string(Encoding encoding) noexcept;

/// One physical input channel.
struct InputChannel {
  std::string name;                    ///< e.g. "sonar_0_m", "compass_deg"
  Encoding encoding = Encoding::linear;///< see Encoding
  Range range;                         ///< used by linear only (angles are in degrees)
  friend bool operator==(const InputChannel&, const InputChannel&) = default;
};

/// One physical output channel (always linear from its range).
struct OutputChannel {
  std::string name;  ///< e.g. "wheel_left_rad_s"
  Range range;       ///< e.g. the wheel speed limits
  friend bool operator==(const OutputChannel&, const OutputChannel&) = default;
};

/// The scaling of a model's inputs and outputs.
class Normalization {
 public:
  /// No channels; add them with add_input()/add_output().
  Normalization() = default;
  /// D linear inputs and K linear outputs on [-1, 1]: the identity map
  /// (bit-exact), named in0.. and out0...
  static Normalization identity(std::size_t inputs, std::size_t outputs);

  /// Append an input channel; error "bad_normalization" for an empty or
  /// duplicate name or, for linear, a range that is not finite with min < max.
  common::Result<void> add_input(InputChannel channel);
  /// Append an output channel; same checks as add_input.
  common::Result<void> add_output(OutputChannel channel);

  /// Physical inputs (one per input channel).
  std::size_t physical_input_dim() const noexcept { return inputs_.size(); }
  /// Network inputs: one per channel, two for angle_sincos.
  std::size_t network_input_dim() const noexcept { return network_inputs_; }
  /// Outputs (same count on both sides).
  std::size_t output_dim() const noexcept { return outputs_.size(); }
  /// The channels, in order.
  const std::vector<InputChannel>& inputs() const noexcept { return inputs_; }
  const std::vector<OutputChannel>& outputs() const noexcept { return outputs_; }

  /// physical (physical_input_dim) -> net (network_input_dim). Returns false
  /// when some physical value is not finite; that channel's network inputs
  /// are then NaN so a careless caller cannot mistake them for data.
  bool encode_inputs(std::span<const double> physical, std::span<double> net) const noexcept;
  /// physical outputs (targets) -> net, clamped to [-1, 1]; false if a value is not finite.
  bool encode_outputs(std::span<const double> physical, std::span<double> net) const noexcept;
  /// net outputs -> physical, clamped to each output's range (never beyond
  /// the wheel speed limits); false if a value is not finite (output then NaN).
  bool decode_outputs(std::span<const double> net, std::span<double> physical) const noexcept;

  friend bool operator==(const Normalization&, const Normalization&) = default;

 private:
  std::vector<InputChannel> inputs_;
  std::vector<OutputChannel> outputs_;
  std::size_t network_inputs_ = 0;
};

}  // namespace learn
