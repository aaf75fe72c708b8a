#pragma once
// The Motors Control Module over serial: state kept from its frames (pure,
// explicit times, unit-testable without a line) and the BoardPart that owns
// the line.

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>

#include "hal/boards/part.hpp"
#include "hal/serial/board_link.hpp"

namespace hal::serial {

/// What the host knows of the MCM, updated from its frames.
class McmState {
 public:
  /// The line came up (again): the next feedback re-bases the tick unwrap.
  void on_link_up() noexcept { have_base_ = false; }
  /// Applies one frame received at steady time t.
  void on_frame(const Frame& f, common::Duration t) noexcept;
  /// True when feedback arrived within `timeout` of `now`.
  [[nodiscard]] bool fresh(common::Duration now, common::Duration timeout) const noexcept;

  /// [ticks] cumulative since configure, unwrapped from the board's int32.
  std::array<std::int64_t, 2> ticks{};
  std::array<double, 2> speed_rad_s{};  ///< [rad/s] measured
  std::uint16_t fault_bits = 0;         ///< last STATUS
  std::optional<PidGains> gains_ack;    ///< last PID_GAINS_ACK
  common::Duration last_feedback{0};    ///< steady time of the last ENCODER_FEEDBACK
  bool have_feedback = false;

 private:
  std::array<std::int32_t, 2> last_raw_{};
  bool have_base_ = false;
};

struct McmConfig {
  std::string device;  ///< e.g. /dev/ttyUSB0
  int baud = 115200;
  /// No feedback for this long = board silent (fault) [ns].
  common::Duration silence_timeout = std::chrono::milliseconds(300);
  std::chrono::milliseconds hello_timeout{500};
  std::optional<PidGains> gains;  ///< sent at activate() when set
};

class SerialMcm final : public boards::BoardPart {
 public:
  /// `opener` defaults to open_serial_port(device, baud).
  explicit SerialMcm(McmConfig config, BoardLink::Opener opener = {});
  ~SerialMcm() override { shutdown(); }

  [[nodiscard]] std::string name() const override { return "mcm (" + config_.device + ")"; }
  [[nodiscard]] bool drives_wheels() const noexcept override { return true; }
  common::Result<void> configure() override;
  common::Result<void> activate() override;
  common::Result<void> deactivate() override;
  void shutdown() noexcept override { link_->stop(); }
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status write(const WheelCommand& cmd) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;
  [[nodiscard]] boards::PartHealth health() const noexcept override { return health_.health(); }

  /// Line counters (tests, status pages).
  [[nodiscard]] LinkStats link_stats() const noexcept { return link_->stats(); }
  /// The last STATUS fault bits.
  [[nodiscard]] std::uint16_t fault_bits() const noexcept;

 private:
  McmConfig config_;
  mutable std::mutex mutex_;  // guards state_ between the reader thread and read()
  McmState state_;
  std::unique_ptr<BoardLink> link_;
  boards::HealthWatch health_;
  bool active_ = false;   // between activate() and deactivate()
  std::atomic<bool> powered_{false};  // active and no emergency stop (read by the reader thread)
};

}  // namespace hal::serial
