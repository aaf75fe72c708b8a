#include "hal/camera/sim_camera.hpp"

namespace hal {

const char* to_string(PixelFormat f) noexcept {
  switch (f) {
    case PixelFormat::rgb24: return "rgb24";
    case PixelFormat::yuyv: return "yuyv";
    case PixelFormat::mjpeg: return "mjpeg";
  }
  return "rgb24";
}

SimCamera::SimCamera(sim::World world, sim::CameraOptions options, PoseSource source)
    : world_(std::move(world)), options_(options), source_(std::move(source)) {}

common::Result<void> SimCamera::open() {
  if (!source_) return common::fail("no_device", name() + ": no pose source");
  open_ = true;
  sequence_ = 0;
  return {};
}

common::Result<void> SimCamera::capture(CameraFrame& out) {
  if (!open_) return common::fail("wrong_state", name() + ": capture() before open()");
  const auto at = source_();
  if (!at) return common::fail("no_pose", name() + ": no pose published yet");
  const Pose2D& p = at->second;
  sim::render_camera(world_, sim::Pose{p.x_m, p.y_m, p.heading_rad}, options_, image_);
  out.capture_t = at->first;
  out.sequence = ++sequence_;
  out.width = image_.width;
  out.height = image_.height;
  out.format = PixelFormat::rgb24;
  out.data.assign(image_.rgb.begin(), image_.rgb.end());  // no allocation once out.data has the size
  return {};
}

CameraIntrinsics SimCamera::intrinsics() const {
  const double f = sim::focal_px(options_);
  return CameraIntrinsics{f, f, options_.width / 2.0, options_.height / 2.0};
}

std::string SimCamera::name() const {
  return "sim camera " + std::to_string(options_.width) + "x" + std::to_string(options_.height);
}

}  // namespace hal
