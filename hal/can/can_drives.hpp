#pragma once
// Two wheel drives on CAN as the robot's motor part: version check at
// configure, NMT start/stop at activate/deactivate, velocity setpoints in
// write(), feedback from a reader thread into a latest-value snapshot.

#include <array>
#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "hal/boards/part.hpp"
#include "hal/can/can_socket.hpp"
#include "hal/can/protocol.hpp"

namespace hal::can {

/// What the host knows of the two drives (pure; explicit steady times).
class DrivePairState {
 public:
  DrivePairState(std::uint8_t left_node, std::uint8_t right_node) noexcept : nodes_{left_node, right_node} {}
  /// Applies one frame received at steady time t.
  void on_frame(const can_frame& f, common::Duration t) noexcept;
  /// Both drives sent feedback within `timeout` of `now`.
  [[nodiscard]] bool fresh(common::Duration now, common::Duration timeout) const noexcept;
  /// Index (0 left, 1 right) of `node`, or -1.
  [[nodiscard]] int index_of(std::uint8_t node) const noexcept;

  std::array<std::int64_t, 2> ticks{};  ///< [ticks] cumulative, unwrapped
  std::array<double, 2> speed_rad_s{};  ///< [rad/s]
  std::array<NodeState, 2> state{NodeState::boot_up, NodeState::boot_up};
  std::array<std::uint8_t, 2> fault_bits{};
  std::array<std::optional<VersionReply>, 2> version;
  std::array<common::Duration, 2> last_feedback{};
  std::array<bool, 2> have_feedback{};

 private:
  std::array<std::uint8_t, 2> nodes_;
  std::array<std::int32_t, 2> last_raw_{};
};

struct CanDrivesConfig {
  std::string interface = "can0";  ///< SocketCAN interface name
  std::uint8_t left_node = 1;      ///< CAN node id of the left drive (1..127)
  std::uint8_t right_node = 2;
  /// No feedback from a drive for this long = fault [ns].
  common::Duration silence_timeout = std::chrono::milliseconds(300);
  std::chrono::milliseconds version_timeout{500};
};

class CanDrives final : public boards::BoardPart {
 public:
  /// Opens the socket on configure(); tests pass `opener` returning one end
  /// of a socketpair.
  using Opener = std::function<common::Result<CanSocket>()>;
  explicit CanDrives(CanDrivesConfig config, Opener opener = {});
  ~CanDrives() override { shutdown(); }

  [[nodiscard]] std::string name() const override { return "can drives (" + config_.interface + ")"; }
  [[nodiscard]] bool drives_wheels() const noexcept override { return true; }
  common::Result<void> configure() override;
  common::Result<void> activate() override;
  common::Result<void> deactivate() override;
  void shutdown() noexcept override;
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status write(const WheelCommand& cmd) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;
  [[nodiscard]] boards::PartHealth health() const noexcept override { return health_.health(); }

 private:
  void run() noexcept;
  bool send(const can_frame& f) noexcept;

  CanDrivesConfig config_;
  Opener opener_;
  std::mutex socket_mutex_;  // serialises sends from the control and reader threads
  CanSocket socket_;
  std::mutex mutex_;  // guards state_
  DrivePairState state_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> socket_failed_{false};
  std::atomic<std::uint32_t> bad_frames_{0};
  boards::HealthWatch health_;
  bool active_ = false;
  bool powered_ = false;
};

}  // namespace hal::can
