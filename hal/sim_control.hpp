#pragma once
// What only a simulated robot can do: be placed somewhere, have its sensor
// noise changed. obms receives this interface (never a backend type) from
// main() when it runs a simulated backend, so experiments can reset the
// robot between runs through the protocol.

#include <cstdint>
#include <string>

#include "hal/robot.hpp"

namespace hal {

class SimControl {
 public:
  virtual ~SimControl() = default;
  /// Places the robot at `pose`, at rest, bumpers released, emergency stop
  /// cleared, PID state reset. Fails when the pose overlaps an obstacle.
  virtual common::Result<void> place(const Pose2D& pose) = 0;
  /// Scales every sensor noise (0 = exact geometry, 1 = the configured noise).
  virtual void set_noise_scale(double scale) = 0;
  /// Restarts the noise generator from `seed` (same seed, same readings).
  virtual void reseed(std::uint64_t seed) = 0;
  /// The world's name, as in its file.
  [[nodiscard]] virtual std::string world_name() const = 0;
};

}  // namespace hal
