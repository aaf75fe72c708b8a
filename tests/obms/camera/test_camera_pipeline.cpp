// The camera pipeline (issue 30): JPEG encoding with libturbojpeg (decoded
// back here with the same library), frames only while someone watches, and
// [camera] in obms.toml.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>

#include <turbojpeg.h>

#include "hal/camera/sim_camera.hpp"
#include "obms/camera/camera_pipeline.hpp"
#include "obms/config.hpp"
#include "tests/obms/camera/camera_test_world.hpp"

namespace {

using camera_test::one_wall;

hal::CameraFrame rendered_frame() {
  sim::RgbImage img;
  sim::render_camera(one_wall(), sim::Pose{0.0, 0.0, 0.0}, sim::CameraOptions{}, img);
  hal::CameraFrame f;
  f.width = img.width;
  f.height = img.height;
  f.data = img.rgb;
  return f;
}

TEST(EncodeJpeg, GivesAJpegThatDecodesToTheRenderedImage) {
  const hal::CameraFrame f = rendered_frame();
  std::string jpeg;
  ASSERT_TRUE(obms::encode_jpeg(f, 80, jpeg));
  ASSERT_GT(jpeg.size(), 4u);
  EXPECT_EQ(static_cast<unsigned char>(jpeg[0]), 0xffu);  // SOI
  EXPECT_EQ(static_cast<unsigned char>(jpeg[1]), 0xd8u);
  EXPECT_EQ(static_cast<unsigned char>(jpeg[jpeg.size() - 2]), 0xffu);  // EOI
  EXPECT_EQ(static_cast<unsigned char>(jpeg[jpeg.size() - 1]), 0xd9u);
  EXPECT_LT(jpeg.size(), f.data.size() / 5) << "a 320x240 render compresses well at quality 80";

  tjhandle d = tjInitDecompress();
  ASSERT_NE(d, nullptr);
  int w = 0, h = 0, sub = 0, space = 0;
  const auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  ASSERT_EQ(tjDecompressHeader3(d, src, jpeg.size(), &w, &h, &sub, &space), 0);
  EXPECT_EQ(w, 320);
  EXPECT_EQ(h, 240);
  std::vector<unsigned char> rgb(static_cast<std::size_t>(w) * h * 3);
  ASSERT_EQ(tjDecompress2(d, src, jpeg.size(), rgb.data(), w, 0, h, TJPF_RGB, 0), 0);
  tjDestroy(d);
  double err = 0.0;
  for (std::size_t i = 0; i < rgb.size(); ++i) err += std::abs(int(rgb[i]) - int(f.data[i]));
  EXPECT_LT(err / static_cast<double>(rgb.size()), 4.0) << "mean absolute error per channel";
}

TEST(EncodeJpeg, AFrameOfTheWrongSizeIsAnErrorNamingIt) {
  hal::CameraFrame f = rendered_frame();
  f.data.resize(100);
  std::string jpeg;
  auto r = obms::encode_jpeg(f, 80, jpeg);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("rgb24 320x240 frame has 100 bytes, not 230400"), std::string::npos)
      << r.error().message;
}

TEST(EncodeJpeg, YuyvIsConverted) {
  hal::CameraFrame f;
  f.width = 64;
  f.height = 32;
  f.format = hal::PixelFormat::yuyv;
  f.data.assign(64 * 32 * 2, 0);
  for (std::size_t i = 0; i < f.data.size(); i += 2) {
    f.data[i] = 235;      // Y: white
    f.data[i + 1] = 128;  // U, V: no colour
  }
  std::string jpeg;
  ASSERT_TRUE(obms::encode_jpeg(f, 90, jpeg));
  tjhandle d = tjInitDecompress();
  std::vector<unsigned char> rgb(64 * 32 * 3);
  ASSERT_EQ(tjDecompress2(d, reinterpret_cast<const unsigned char*>(jpeg.data()), jpeg.size(), rgb.data(), 64, 0, 32,
                          TJPF_RGB, 0), 0);
  tjDestroy(d);
  for (auto v : rgb) ASSERT_GE(v, 250);
}

// Frames come only while someone watches: no viewer, no render.
TEST(CameraPipeline, RendersOnlyWhileSomeoneWatches) {
  std::mutex m;
  std::condition_variable cv;
  std::vector<std::shared_ptr<const obms::JpegFrame>> got;
  std::size_t poses_asked = 0;
  auto camera = std::make_unique<hal::SimCamera>(one_wall(), sim::CameraOptions{}, [&] {
    std::lock_guard lock(m);
    ++poses_asked;
    return std::optional{std::pair{common::from_seconds(3.25), hal::Pose2D{0.0, 0.0, 0.0}}};
  });
  obms::CameraPipeline pipe(std::move(camera), 50.0, 80, [&](std::shared_ptr<const obms::JpegFrame> f) {
    std::lock_guard lock(m);
    got.push_back(std::move(f));
    cv.notify_all();
  });
  ASSERT_TRUE(pipe.start());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // 10 periods at 50 Hz
  {
    std::lock_guard lock(m);
    EXPECT_EQ(poses_asked, 0u) << "nothing is captured without a viewer";
    EXPECT_TRUE(got.empty());
  }
  pipe.set_viewers(1);
  {
    std::unique_lock lock(m);
    ASSERT_TRUE(cv.wait_for(lock, std::chrono::seconds(10), [&] { return got.size() >= 2; }));
    EXPECT_EQ(got[0]->capture_t, common::from_seconds(3.25));
    EXPECT_EQ(got[0]->width, 320u);
    EXPECT_EQ(got[1]->sequence, got[0]->sequence + 1);
    EXPECT_EQ(static_cast<unsigned char>(got[0]->jpeg[1]), 0xd8u);
  }
  pipe.set_viewers(0);
  pipe.stop();
  EXPECT_GE(pipe.frames(), 2u);
}

TEST(CameraConfig, ParsesAndNamesBadValues) {
  auto c = obms::parse_config("[camera]\nenabled = true\nbackend = \"sim\"\nwidth = 160\nheight = 120\nrate_hz = 5\n"
                              "jpeg_quality = 60\n",
                              "obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(c->camera.enabled);
  EXPECT_EQ(c->camera.width, 160u);
  EXPECT_EQ(c->camera.jpeg_quality, 60);
  EXPECT_TRUE(obms::validate(*c));
  auto bad = obms::parse_config("[camera]\nbackend = \"usb\"\n", "obms.toml");
  ASSERT_TRUE(bad);
  auto v = obms::validate(*bad);
  ASSERT_FALSE(v);
  EXPECT_NE(v.error().message.find("camera.backend"), std::string::npos) << v.error().message;
  auto q = obms::parse_config("[camera]\njpeg_quality = 0\n", "obms.toml");
  ASSERT_FALSE(q);
  EXPECT_NE(q.error().message.find("jpeg_quality"), std::string::npos) << q.error().message;
  auto key = obms::parse_config("[camera]\nfps = 3\n", "obms.toml");
  ASSERT_FALSE(key);
  EXPECT_NE(key.error().message.find("fps"), std::string::npos);
}

}  // namespace
