#pragma once
// The image module of the paper (section 2.1): a camera beside hal::Robot.
// Kept out of hal/robot.hpp (and so out of every file that includes it):
// only the camera's own thread and its consumers include this header.
//
// Threads: capture() may block for up to a frame period (a real device
// waits for the next frame); only the camera thread calls it, never the
// control thread, which never waits for a frame. Frames carry the control
// clock's time of their capture, so a consumer can match them to telemetry.
//
// Backends: hal/camera/sim_camera (rendered from the simulator's world at
// the pose the control thread last published). obms runs a camera through
// obms/camera/camera_pipeline.hpp. hal/camera/v4l2_camera: a V4L2 device
// (MJPEG or YUYV, mmap streaming) behind a system-call seam; tested with a
// fake device only (no /dev/video on the build machine).

#include <cstdint>
#include <string>
#include <vector>

#include "common/clock.hpp"
#include "common/result.hpp"

namespace hal {

enum class PixelFormat : std::uint8_t {
  rgb24,  ///< 3 bytes per pixel, R G B, rows top first
  yuyv,   ///< YUV 4:2:2, 2 bytes per pixel (V4L2_PIX_FMT_YUYV)
  mjpeg,  ///< one JPEG image per frame (V4L2_PIX_FMT_MJPEG)
};
/// "rgb24", "yuyv", "mjpeg".
[[nodiscard]] const char* to_string(PixelFormat f) noexcept;

/// One image.
struct CameraFrame {
  common::Duration capture_t{0};  ///< [ns] control-clock time the image shows
  std::uint64_t sequence = 0;     ///< frames captured since open(), from 1
  std::uint32_t width = 0;        ///< [px]
  std::uint32_t height = 0;       ///< [px]
  PixelFormat format = PixelFormat::rgb24;
  std::vector<std::uint8_t> data;  ///< the pixels in `format` (reused between frames)
};

/// The pinhole model of the lens (foxglove.CameraCalibration's K).
struct CameraIntrinsics {
  double fx_px = 0.0;  ///< [px] focal length along x
  double fy_px = 0.0;  ///< [px] along y
  double cx_px = 0.0;  ///< [px] principal point
  double cy_px = 0.0;  ///< [px]
};

class Camera {
 public:
  Camera() = default;
  virtual ~Camera() = default;
  Camera(const Camera&) = delete;
  Camera& operator=(const Camera&) = delete;

  /// Opens the device. A missing camera is an error naming it; obms treats
  /// it as a warning, never as a failed start.
  virtual common::Result<void> open() = 0;
  /// Closes the device (also done by the destructor).
  virtual void close() noexcept = 0;
  /// The next frame into `out` (camera thread only; may block up to a period).
  virtual common::Result<void> capture(CameraFrame& out) = 0;
  [[nodiscard]] virtual CameraIntrinsics intrinsics() const = 0;
  /// For messages, e.g. "sim camera 320x240" or "/dev/video0".
  [[nodiscard]] virtual std::string name() const = 0;
};

}  // namespace hal
