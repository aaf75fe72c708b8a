#include "obms/camera/camera_pipeline.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include <turbojpeg.h>

namespace obms {

namespace {

// One compressor per thread (a tjhandle is not thread-safe), kept for the
// thread's life: no set-up per frame.
struct Compressor {
  tjhandle handle = tjInitCompress();
  std::vector<std::uint8_t> rgb;  // a YUYV frame converted
  ~Compressor() {
    if (handle != nullptr) tjDestroy(handle);
  }
};

std::uint8_t clamp8(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

// BT.601 limited range (what V4L2 cameras send as YUYV), integer arithmetic.
void yuyv_to_rgb(const hal::CameraFrame& f, std::vector<std::uint8_t>& rgb) {
  rgb.resize(static_cast<std::size_t>(f.width) * f.height * 3);
  const std::size_t pairs = static_cast<std::size_t>(f.width) * f.height / 2;
  for (std::size_t i = 0; i < pairs; ++i) {
    const std::uint8_t* s = &f.data[4 * i];
    const int u = s[1] - 128, v = s[3] - 128;
    for (int k = 0; k < 2; ++k) {
      const int c = 298 * (s[2 * k] - 16);
      std::uint8_t* d = &rgb[6 * i + 3 * static_cast<std::size_t>(k)];
      d[0] = clamp8((c + 409 * v + 128) >> 8);
      d[1] = clamp8((c - 100 * u - 208 * v + 128) >> 8);
      d[2] = clamp8((c + 516 * u + 128) >> 8);
    }
  }
}

}  // namespace

common::Result<void> encode_jpeg(const hal::CameraFrame& frame, int quality, std::string& out) {
  const std::size_t pixels = static_cast<std::size_t>(frame.width) * frame.height;
  const std::string what = std::string(hal::to_string(frame.format)) + " " + std::to_string(frame.width) + "x" +
                           std::to_string(frame.height);
  if (frame.format == hal::PixelFormat::mjpeg) {
    out.assign(frame.data.begin(), frame.data.end());
    return {};
  }
  if (pixels == 0 || frame.width % 2 != 0) return common::fail("bad_frame", "jpeg: cannot encode a " + what + " frame");
  const std::size_t need = frame.format == hal::PixelFormat::rgb24 ? 3 * pixels : 2 * pixels;
  if (frame.data.size() != need) {
    return common::fail("bad_frame", "jpeg: a " + what + " frame has " + std::to_string(frame.data.size()) +
                                         " bytes, not " + std::to_string(need));
  }
  static thread_local Compressor c;
  if (c.handle == nullptr) return common::fail("io", "jpeg: libturbojpeg: " + std::string(tjGetErrorStr()));
  const std::uint8_t* rgb = frame.data.data();
  if (frame.format == hal::PixelFormat::yuyv) {
    yuyv_to_rgb(frame, c.rgb);
    rgb = c.rgb.data();
  }
  unsigned char* buf = nullptr;
  unsigned long size = 0;
  const int w = static_cast<int>(frame.width), h = static_cast<int>(frame.height);
  if (tjCompress2(c.handle, rgb, w, 0, h, TJPF_RGB, &buf, &size, TJSAMP_420, std::clamp(quality, 1, 100),
                  TJFLAG_FASTDCT) != 0) {
    const std::string why = tjGetErrorStr2(c.handle);
    tjFree(buf);
    return common::fail("io", "jpeg: encoding a " + what + " frame: " + why);
  }
  out.assign(reinterpret_cast<const char*>(buf), size);
  tjFree(buf);
  return {};
}

CameraPipeline::CameraPipeline(std::unique_ptr<hal::Camera> camera, double rate_hz, int jpeg_quality, Sink sink)
    : camera_(std::move(camera)), rate_hz_(rate_hz), quality_(jpeg_quality), sink_(std::move(sink)) {
  name_ = camera_->name();
  intrinsics_ = camera_->intrinsics();
}

CameraPipeline::~CameraPipeline() { stop(); }

common::Result<void> CameraPipeline::start() {
  if (thread_.joinable()) return {};
  if (auto r = camera_->open(); !r) return r;
  {
    std::lock_guard lock(mutex_);
    stop_ = false;
  }
  thread_ = std::thread([this] { run(); });
  return {};
}

void CameraPipeline::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) {
    thread_.join();
    camera_->close();
  }
}

void CameraPipeline::set_viewers(std::size_t viewers) {
  {
    std::lock_guard lock(mutex_);
    viewers_ = viewers;
  }
  cv_.notify_all();
}

void CameraPipeline::set_recording(double rate_hz, std::function<bool()> wanted) {
  std::lock_guard lock(mutex_);
  record_rate_hz_ = rate_hz;
  record_wanted_ = std::move(wanted);
}

std::uint64_t CameraPipeline::frames() const {
  std::lock_guard lock(mutex_);
  return frames_;
}

void CameraPipeline::run() {
  using clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(1.0 / rate_hz_));
  const auto record_period =
      record_rate_hz_ > 0.0
          ? std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(1.0 / record_rate_hz_))
          : period;
  hal::CameraFrame raw;
  std::string last_error;
  auto next = clock::now();
  std::unique_lock lock(mutex_);
  auto recording = [this] { return record_rate_hz_ > 0.0 && record_wanted_ && record_wanted_(); };
  while (!stop_) {
    // Nobody watching and nothing to record: sleep until someone watches
    // (nothing is rendered); a session opening is seen within 0.25 s.
    while (!stop_ && viewers_ == 0 && !recording()) {
      cv_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_ || viewers_ > 0; });
    }
    if (stop_) break;
    const bool watched = viewers_ > 0;
    lock.unlock();
    auto frame = std::make_shared<JpegFrame>();
    auto r = camera_->capture(raw);
    if (r) r = encode_jpeg(raw, quality_, frame->jpeg);
    if (r) {
      frame->capture_t = raw.capture_t;
      frame->sequence = raw.sequence;
      frame->width = raw.width;
      frame->height = raw.height;
      last_error.clear();
      sink_(std::move(frame));
    } else if (r.error().message != last_error) {
      // Logged once per different error ("no pose yet" until the first tick).
      last_error = r.error().message;
      spdlog::warn("camera {}: {}", name_, last_error);
    }
    lock.lock();
    if (r) ++frames_;
    // At rate_hz; a late frame does not make the next ones come faster.
    next = std::max(next + (watched ? period : record_period), clock::now());
    cv_.wait_until(lock, next, [this] { return stop_; });
  }
}

}  // namespace obms
