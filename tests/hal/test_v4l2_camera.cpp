// hal::V4l2Camera through its system-call seam (issue 30): the build machine
// has no /dev/video*, so a fake device answers the V4L2 ioctls the way the
// kernel documents them (formats, mmap buffers, queue/dequeue, streaming).
#include <gtest/gtest.h>

#include <cerrno>
#include <deque>

#include <linux/videodev2.h>

#include "hal/camera/v4l2_camera.hpp"

namespace {

struct FakeDevice {
  bool present = true;
  std::vector<std::uint32_t> formats{V4L2_PIX_FMT_YUYV};  // what S_FMT accepts
  std::uint32_t width = 640, height = 480;                // the size the device picks
  std::vector<std::vector<std::uint8_t>> memory;
  std::deque<std::uint32_t> queued;
  bool streaming = false;
  int maps = 0, closes = 0;
  std::uint8_t next_value = 1;
};

class FakeIo final : public hal::V4l2Io {
 public:
  explicit FakeIo(FakeDevice& d) : d_(d) {}
  int open(const std::string&) override {
    if (!d_.present) {
      errno = ENOENT;
      return -1;
    }
    return 7;
  }
  int close(int) override {
    ++d_.closes;
    return 0;
  }
  int ioctl(int fd, unsigned long request, void* arg) override {
    EXPECT_EQ(fd, 7);
    switch (request) {
      case VIDIOC_QUERYCAP: {
        auto* c = static_cast<v4l2_capability*>(arg);
        c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
        return 0;
      }
      case VIDIOC_S_FMT: {
        auto* f = static_cast<v4l2_format*>(arg);
        // Like a driver: an unsupported format is replaced by its own.
        if (std::find(d_.formats.begin(), d_.formats.end(), f->fmt.pix.pixelformat) == d_.formats.end())
          f->fmt.pix.pixelformat = d_.formats.front();
        f->fmt.pix.width = d_.width;
        f->fmt.pix.height = d_.height;
        return 0;
      }
      case VIDIOC_S_PARM: return 0;
      case VIDIOC_REQBUFS: {
        auto* r = static_cast<v4l2_requestbuffers*>(arg);
        EXPECT_EQ(r->memory, V4L2_MEMORY_MMAP);
        d_.memory.assign(r->count, std::vector<std::uint8_t>(d_.width * d_.height * 2));
        return 0;
      }
      case VIDIOC_QUERYBUF: {
        auto* b = static_cast<v4l2_buffer*>(arg);
        b->length = static_cast<std::uint32_t>(d_.memory.at(b->index).size());
        b->m.offset = b->index * 4096u;
        return 0;
      }
      case VIDIOC_QBUF: d_.queued.push_back(static_cast<v4l2_buffer*>(arg)->index); return 0;
      case VIDIOC_STREAMON: d_.streaming = true; return 0;
      case VIDIOC_STREAMOFF: d_.streaming = false; return 0;
      case VIDIOC_DQBUF: {
        if (!d_.streaming || d_.queued.empty()) {
          errno = EAGAIN;
          return -1;
        }
        auto* b = static_cast<v4l2_buffer*>(arg);
        b->index = d_.queued.front();
        d_.queued.pop_front();
        auto& mem = d_.memory[b->index];
        std::fill(mem.begin(), mem.end(), d_.next_value++);
        b->bytesused = static_cast<std::uint32_t>(mem.size());
        return 0;
      }
      default: errno = EINVAL; return -1;
    }
  }
  void* mmap(std::size_t length, int, std::int64_t offset) override {
    const auto i = static_cast<std::size_t>(offset / 4096);
    EXPECT_EQ(length, d_.memory.at(i).size());
    ++d_.maps;
    return d_.memory[i].data();
  }
  int munmap(void*, std::size_t) override {
    --d_.maps;
    return 0;
  }
  int poll_readable(int, int) override { return d_.queued.empty() ? 0 : 1; }

 private:
  FakeDevice& d_;
};

hal::V4l2Camera camera(FakeDevice& d) {
  return hal::V4l2Camera(hal::V4l2Options{}, [] { return common::from_seconds(4.5); }, std::make_unique<FakeIo>(d));
}

TEST(V4l2Camera, StreamsYuyvThroughMmapBuffersStampedWithTheControlClock) {
  FakeDevice d;
  auto cam = camera(d);
  ASSERT_TRUE(cam.open());
  EXPECT_TRUE(d.streaming);
  EXPECT_EQ(d.maps, 4);
  EXPECT_EQ(cam.format(), hal::PixelFormat::yuyv) << "no MJPEG offered: YUYV";
  hal::CameraFrame f;
  for (int i = 1; i <= 6; ++i) {  // more frames than buffers: each is queued again
    ASSERT_TRUE(cam.capture(f));
    EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(i));
    EXPECT_EQ(f.width, 640u) << "the size the device chose";
    EXPECT_EQ(f.data.size(), 640u * 480u * 2u);
    EXPECT_EQ(f.data[0], i);
    EXPECT_EQ(f.capture_t, common::from_seconds(4.5));
  }
  cam.close();
  EXPECT_FALSE(d.streaming);
  EXPECT_EQ(d.maps, 0);
  EXPECT_EQ(d.closes, 1);
}

TEST(V4l2Camera, PrefersMjpeg) {
  FakeDevice d;
  d.formats = {V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG};
  auto cam = camera(d);
  ASSERT_TRUE(cam.open());
  EXPECT_EQ(cam.format(), hal::PixelFormat::mjpeg);
}

TEST(V4l2Camera, AMissingDeviceIsAnErrorNamingIt) {
  FakeDevice d;
  d.present = false;
  auto cam = camera(d);
  auto r = cam.open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_device");
  EXPECT_EQ(r.error().message, "/dev/video0: open: No such file or directory");
}

TEST(V4l2Camera, ADeviceWithoutMjpegOrYuyvIsRefused) {
  FakeDevice d;
  d.formats = {V4L2_PIX_FMT_RGB24};
  auto cam = camera(d);
  auto r = cam.open();
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("neither MJPEG nor YUYV"), std::string::npos);
  EXPECT_EQ(d.closes, 1);
}

TEST(V4l2Camera, NoFrameWithinASecondIsATimeout) {
  FakeDevice d;
  auto cam = camera(d);
  ASSERT_TRUE(cam.open());
  d.queued.clear();  // the device stopped delivering (unplugged)
  hal::CameraFrame f;
  auto r = cam.capture(f);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "timeout");
}

}  // namespace
