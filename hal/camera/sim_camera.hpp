#pragma once
// The simulated camera: sim::render_camera at the pose the control thread
// last published. The Simulation itself belongs to the control thread, so
// the camera never touches it: it asks a PoseSource (thread-safe, e.g. the
// blackboard's latest snapshot truth) for the newest (time, pose).

#include <functional>
#include <mutex>
#include <optional>
#include <utility>

#include "hal/camera.hpp"
#include "hal/robot.hpp"
#include "sim/camera.hpp"
#include "sim/world.hpp"

namespace hal {

class SimCamera final : public Camera {
 public:
  /// The newest ground-truth pose and its control-clock time; none before the first tick.
  using PoseSource = std::function<std::optional<std::pair<common::Duration, Pose2D>>()>;
  SimCamera(sim::World world, sim::CameraOptions options, PoseSource source);
  ~SimCamera() override { close(); }

  common::Result<void> open() override;
  void close() noexcept override { open_ = false; }
  /// Renders at the source's newest pose (RGB24). Error "no_pose" before the first one.
  common::Result<void> capture(CameraFrame& out) override;
  [[nodiscard]] CameraIntrinsics intrinsics() const override;
  [[nodiscard]] std::string name() const override;

 private:
  sim::World world_;
  sim::CameraOptions options_;
  PoseSource source_;
  sim::RgbImage image_;
  std::uint64_t sequence_ = 0;
  bool open_ = false;
};

}  // namespace hal
