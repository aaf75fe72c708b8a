// hal::SimCamera (issue 30): frames rendered at the pose its source
// publishes, stamped with that pose's control-clock time.
#include <gtest/gtest.h>

#include "hal/camera/sim_camera.hpp"

namespace {

TEST(SimCamera, FramesCarryThePublishedTimeAndTheRenderedImage) {
  sim::World w;
  w.name = "one wall";
  w.walls = {sim::Segment{{2.2, -0.5}, {2.2, 0.5}}};
  std::optional<std::pair<common::Duration, hal::Pose2D>> published;
  hal::SimCamera cam(w, sim::CameraOptions{}, [&] { return published; });
  ASSERT_TRUE(cam.open());
  hal::CameraFrame frame;
  auto none = cam.capture(frame);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "no_pose");
  published = std::pair{common::from_seconds(12.5), hal::Pose2D{0.0, 0.0, 0.0}};
  ASSERT_TRUE(cam.capture(frame));
  EXPECT_EQ(frame.capture_t, common::from_seconds(12.5));
  EXPECT_EQ(frame.sequence, 1u);
  EXPECT_EQ(frame.width, 320u);
  EXPECT_EQ(frame.height, 240u);
  EXPECT_EQ(frame.format, hal::PixelFormat::rgb24);
  sim::RgbImage expected;
  sim::render_camera(w, sim::Pose{0.0, 0.0, 0.0}, sim::CameraOptions{}, expected);
  EXPECT_EQ(frame.data, expected.rgb);
  const auto k = cam.intrinsics();
  EXPECT_NEAR(k.fx_px, 277.128, 1e-3);
  EXPECT_EQ(k.cx_px, 160.0);
  cam.close();
  EXPECT_FALSE(cam.capture(frame));
}

}  // namespace
