#pragma once
// One sensory-motor sample as the control loop hands it to the store: every
// sensor reading, the operator's command, the command applied to the wheels
// and what the learner said, for one tick. A flat value (no allocation), so
// the control loop can copy it into a bounded queue without waiting.

#include <array>
#include <cstdint>
#include <optional>

#include "hal/robot.hpp"

namespace store {

/// Name of the mode active during a tick ("idle", "teleop", "autonomous",
/// "estop", "fault", "replay" or a user mode), NUL-padded.
using ModeName = std::array<char, 24>;

struct Sample {
  std::uint64_t tick = 0;                     ///< control-loop tick number since start
  ModeName mode{};                            ///< mode that produced the command
  bool learning = false;                      ///< the learner was trained on this tick
  hal::SensorFrame frame;                     ///< everything read this tick (frame.t = tick time)
  std::optional<hal::Pose2D> pose;            ///< the daemon's odometry this tick (schema 3; absent before)
  std::optional<hal::WheelCommand> operator_cmd;  ///< the operator's command, when one was in force
  hal::WheelCommand wheel_cmd;                ///< what was written to the HAL (after limits)
  std::optional<std::array<double, 2>> learner_out_rad_s;  ///< network output [rad/s], when evaluated
  std::uint32_t units = 0;                    ///< network size after this tick
  std::int64_t episode = 0;                   ///< episode the tick belongs to (schema 4; 0 = none)
  /// What the network was taught this tick ([learning] target: the operator's
  /// command after the limits, or as sent); absent when nothing was learned,
  /// and in files older than schema 5.
  std::optional<hal::WheelCommand> taught_cmd;
};

/// Where the control loop puts samples. offer() never blocks: it returns
/// false (and the sink counts the drop) when the queue is full.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  [[nodiscard]] virtual bool offer(const Sample& sample) noexcept = 0;
};

}  // namespace store
