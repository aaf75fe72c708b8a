#include "hal/camera/v4l2_camera.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>

#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

namespace hal {

namespace {

class SystemIo final : public V4l2Io {
 public:
  int open(const std::string& path) override { return ::open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC); }
  int close(int fd) override { return ::close(fd); }
  int ioctl(int fd, unsigned long request, void* arg) override {
    int r = 0;
    do r = ::ioctl(fd, request, arg);
    while (r == -1 && errno == EINTR);
    return r;
  }
  void* mmap(std::size_t length, int fd, std::int64_t offset) override {
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, static_cast<off_t>(offset));
    return p == MAP_FAILED ? nullptr : p;
  }
  int munmap(void* address, std::size_t length) override { return ::munmap(address, length); }
  int poll_readable(int fd, int timeout_ms) override {
    pollfd p{fd, POLLIN, 0};
    return ::poll(&p, 1, timeout_ms);
  }
};

constexpr std::uint32_t kBuffers = 4;

}  // namespace

std::unique_ptr<V4l2Io> system_v4l2_io() { return std::make_unique<SystemIo>(); }

V4l2Camera::V4l2Camera(V4l2Options options, std::function<common::Duration()> now, std::unique_ptr<V4l2Io> io)
    : options_(std::move(options)), now_(std::move(now)), io_(std::move(io)) {}

common::Result<void> V4l2Camera::fail_call(const char* call) const {
  const int e = errno;
  return common::fail(e == ENOENT || e == ENODEV || e == ENXIO ? "no_device" : "io",
                      options_.device + ": " + call + ": " + std::strerror(e));
}

common::Result<void> V4l2Camera::open() {
  close();
  fd_ = io_->open(options_.device);
  if (fd_ < 0) return fail_call("open");
  auto failed = [this](const char* call) {
    auto r = fail_call(call);
    close();
    return r;
  };
  v4l2_capability cap{};
  if (io_->ioctl(fd_, VIDIOC_QUERYCAP, &cap) != 0) return failed("VIDIOC_QUERYCAP");
  const std::uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  if ((caps & V4L2_CAP_VIDEO_CAPTURE) == 0 || (caps & V4L2_CAP_STREAMING) == 0) {
    close();
    return common::fail("no_device", options_.device + ": not a streaming video capture device");
  }
  // MJPEG first (the camera encodes; obms only passes it on), else YUYV.
  v4l2_format fmt{};
  bool set = false;
  for (const std::uint32_t pix : {V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_YUYV}) {
    fmt = v4l2_format{};
    fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    fmt.fmt.pix.width = options_.width;
    fmt.fmt.pix.height = options_.height;
    fmt.fmt.pix.pixelformat = pix;
    fmt.fmt.pix.field = V4L2_FIELD_NONE;
    if (io_->ioctl(fd_, VIDIOC_S_FMT, &fmt) == 0 && fmt.fmt.pix.pixelformat == pix) {
      set = true;
      break;
    }
  }
  if (!set) {
    close();
    return common::fail("no_device", options_.device + ": offers neither MJPEG nor YUYV");
  }
  format_ = fmt.fmt.pix.pixelformat == V4L2_PIX_FMT_MJPEG ? PixelFormat::mjpeg : PixelFormat::yuyv;
  width_ = fmt.fmt.pix.width;
  height_ = fmt.fmt.pix.height;
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  parm.parm.capture.timeperframe.numerator = 1000;
  parm.parm.capture.timeperframe.denominator = static_cast<std::uint32_t>(std::lround(options_.rate_hz * 1000.0));
  (void)io_->ioctl(fd_, VIDIOC_S_PARM, &parm);  // a device with a fixed rate refuses: not an error
  v4l2_requestbuffers req{};
  req.count = kBuffers;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (io_->ioctl(fd_, VIDIOC_REQBUFS, &req) != 0) return failed("VIDIOC_REQBUFS");
  if (req.count == 0) {
    close();
    return common::fail("io", options_.device + ": VIDIOC_REQBUFS gave no buffers");
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (io_->ioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) return failed("VIDIOC_QUERYBUF");
    void* p = io_->mmap(b.length, fd_, b.m.offset);
    if (p == nullptr) return failed("mmap");
    buffers_.push_back({p, b.length});
    if (io_->ioctl(fd_, VIDIOC_QBUF, &b) != 0) return failed("VIDIOC_QBUF");
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (io_->ioctl(fd_, VIDIOC_STREAMON, &type) != 0) return failed("VIDIOC_STREAMON");
  streaming_ = true;
  sequence_ = 0;
  return {};
}

void V4l2Camera::close() noexcept {
  if (fd_ < 0) return;
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    (void)io_->ioctl(fd_, VIDIOC_STREAMOFF, &type);
    streaming_ = false;
  }
  for (const auto& b : buffers_) (void)io_->munmap(b.start, b.length);
  buffers_.clear();
  (void)io_->close(fd_);
  fd_ = -1;
}

common::Result<void> V4l2Camera::capture(CameraFrame& out) {
  if (!streaming_) return common::fail("wrong_state", options_.device + ": capture() before open()");
  const int ready = io_->poll_readable(fd_, 1000);
  if (ready < 0) return fail_call("poll");
  if (ready == 0) return common::fail("timeout", options_.device + ": no frame within 1 s (unplugged?)");
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (io_->ioctl(fd_, VIDIOC_DQBUF, &b) != 0) return fail_call("VIDIOC_DQBUF");
  if (b.index >= buffers_.size() || b.bytesused > buffers_[b.index].length) {
    return common::fail("io", options_.device + ": VIDIOC_DQBUF gave a buffer out of range");
  }
  out.capture_t = now_();
  out.sequence = ++sequence_;
  out.width = width_;
  out.height = height_;
  out.format = format_;
  const auto* p = static_cast<const std::uint8_t*>(buffers_[b.index].start);
  out.data.assign(p, p + b.bytesused);
  if (io_->ioctl(fd_, VIDIOC_QBUF, &b) != 0) return fail_call("VIDIOC_QBUF");
  return {};
}

CameraIntrinsics V4l2Camera::intrinsics() const {
  const double w = width_ != 0 ? width_ : options_.width, h = height_ != 0 ? height_ : options_.height;
  const double f = w / 2.0 / std::tan(30.0 * 3.14159265358979323846 / 180.0);
  return CameraIntrinsics{f, f, w / 2.0, h / 2.0};
}

}  // namespace hal
