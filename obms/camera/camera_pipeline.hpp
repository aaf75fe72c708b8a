#pragma once
// The camera pipeline (issue 30): a hal::Camera captured and JPEG-encoded
// (libturbojpeg) on a thread of its own, at [camera] rate_hz, only while
// someone watches (set_viewers > 0): with no viewer the thread sleeps and
// renders nothing, so lock-step experiments pay nothing for a camera.
//
// Threads: the control thread never calls into it and never waits for it
// (the simulated camera reads the pose through Blackboard::latest_truth()).
// Each encoded frame goes to the sink on the camera thread; the sink hands
// it on (e.g. posts it to the watchers' thread) and never blocks.
//
// Only obms/daemon.cpp and tests include this header; libturbojpeg stays in
// camera_pipeline.cpp.

#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/result.hpp"
#include "hal/camera.hpp"

namespace obms {

/// One encoded image.
struct JpegFrame {
  common::Duration capture_t{0};  ///< [ns] control-clock time the image shows
  std::uint64_t sequence = 0;     ///< the camera's frame counter
  std::uint32_t width = 0;        ///< [px]
  std::uint32_t height = 0;       ///< [px]
  std::string jpeg;               ///< a baseline JFIF image (SOI ... EOI)
};

/// Encodes an RGB24 or YUYV frame as JPEG at `quality` (1..100); an MJPEG
/// frame is passed through. Errors name the format and size.
[[nodiscard]] common::Result<void> encode_jpeg(const hal::CameraFrame& frame, int quality, std::string& out);

class CameraPipeline {
 public:
  using Sink = std::function<void(std::shared_ptr<const JpegFrame>)>;
  CameraPipeline(std::unique_ptr<hal::Camera> camera, double rate_hz, int jpeg_quality, Sink sink);
  ~CameraPipeline();
  CameraPipeline(const CameraPipeline&) = delete;
  CameraPipeline& operator=(const CameraPipeline&) = delete;

  /// Opens the camera and starts the thread. An error names the camera
  /// (obms warns and runs without it).
  [[nodiscard]] common::Result<void> start();
  /// Stops and joins the thread, closes the camera (idempotent).
  void stop();
  /// How many subscriptions watch the picture (any thread).
  void set_viewers(std::size_t viewers);
  /// Recording into the store: while `wanted()` is true (a session is open
  /// and the frame budget not reached) the camera captures at `rate_hz`
  /// even when nobody watches (at rate_hz of the constructor when someone
  /// does). Polled by the camera thread every 0.25 s while it idles;
  /// `wanted` must be cheap and thread-safe. Before start().
  void set_recording(double rate_hz, std::function<bool()> wanted);

  [[nodiscard]] hal::CameraIntrinsics intrinsics() const { return intrinsics_; }
  [[nodiscard]] std::string name() const { return name_; }
  /// Frames captured and encoded since start() (any thread).
  [[nodiscard]] std::uint64_t frames() const;

 private:
  void run();

  std::unique_ptr<hal::Camera> camera_;
  double rate_hz_;
  int quality_;
  Sink sink_;
  hal::CameraIntrinsics intrinsics_{};
  std::string name_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::size_t viewers_ = 0;
  double record_rate_hz_ = 0.0;
  std::function<bool()> record_wanted_;
  bool stop_ = false;
  std::uint64_t frames_ = 0;
  std::thread thread_;
};

}  // namespace obms
