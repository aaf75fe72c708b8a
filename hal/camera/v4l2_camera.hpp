#pragma once
// A V4L2 camera (/dev/videoN): MJPEG if the device offers it, else YUYV;
// mmap streaming with four buffers. Every system call goes through V4l2Io,
// so that tests drive the ioctl path with a fake device (the build machine
// has no /dev/video*). Errors name the device and the call that failed.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hal/camera.hpp"

namespace hal {

/// The system calls of a V4L2 capture (the seam; the real one calls libc).
class V4l2Io {
 public:
  virtual ~V4l2Io() = default;
  virtual int open(const std::string& path) = 0;  ///< -1 and errno on failure
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;  ///< -1 and errno on failure
  virtual void* mmap(std::size_t length, int fd, std::int64_t offset) = 0;  ///< nullptr on failure
  virtual int munmap(void* address, std::size_t length) = 0;
  virtual int poll_readable(int fd, int timeout_ms) = 0;  ///< > 0 readable, 0 timeout, -1 error
};
/// The libc calls.
[[nodiscard]] std::unique_ptr<V4l2Io> system_v4l2_io();

struct V4l2Options {
  std::string device = "/dev/video0";
  std::uint32_t width = 320;   ///< [px] asked; the device may choose another size (frames say which)
  std::uint32_t height = 240;  ///< [px]
  double rate_hz = 10.0;       ///< asked with VIDIOC_S_PARM
};

class V4l2Camera final : public Camera {
 public:
  /// `now`: the control clock, stamping each frame when it is dequeued.
  V4l2Camera(V4l2Options options, std::function<common::Duration()> now, std::unique_ptr<V4l2Io> io = system_v4l2_io());
  ~V4l2Camera() override { close(); }

  common::Result<void> open() override;
  void close() noexcept override;
  /// Waits up to a second for a frame; MJPEG or YUYV as negotiated.
  common::Result<void> capture(CameraFrame& out) override;
  /// No calibration is known for a real lens: a 60 degree guess.
  [[nodiscard]] CameraIntrinsics intrinsics() const override;
  [[nodiscard]] std::string name() const override { return options_.device; }
  [[nodiscard]] PixelFormat format() const noexcept { return format_; }

 private:
  common::Result<void> fail_call(const char* call) const;
  struct Buffer {
    void* start = nullptr;
    std::size_t length = 0;
  };
  V4l2Options options_;
  std::function<common::Duration()> now_;
  std::unique_ptr<V4l2Io> io_;
  int fd_ = -1;
  bool streaming_ = false;
  std::vector<Buffer> buffers_;
  PixelFormat format_ = PixelFormat::mjpeg;
  std::uint32_t width_ = 0, height_ = 0;
  std::uint64_t sequence_ = 0;
};

}  // namespace hal
