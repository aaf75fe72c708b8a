// The simulated pinhole camera (sim/camera.hpp): where a wall of known
// geometry must appear in the image, and that the image is deterministic.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/camera.hpp"

namespace sim {
namespace {

// One wall 2 m ahead of the camera, 1 m wide, across the view; nothing else.
World one_wall() {
  World w;
  w.name = "one wall";
  w.walls = {Segment{{2.2, -0.5}, {2.2, 0.5}}};
  return w;
}

TEST(SimCamera, TheWallCoversTheColumnsAndRowsThePinholeGives) {
  const World w = one_wall();
  CameraOptions o;  // 320 x 240, 60 deg, 0.2 m ahead, 0.5 m up; walls 1 m high
  RgbImage img;
  std::vector<ColumnHit> hits;
  render_camera(w, Pose{0.0, 0.0, 0.0}, o, img, &hits);  // the eye at (0.2, 0), looking along +x
  ASSERT_EQ(img.width, 320u);
  ASSERT_EQ(img.height, 240u);
  ASSERT_EQ(img.rgb.size(), 320u * 240u * 3u);
  // f = 160 / tan(30 deg) = 277.13 px. Column u looks (160 - (u + 0.5)) / f
  // metres left per metre ahead; at 2 m the wall's half width 0.5 m is
  // 0.25 f = 69.28 px either side: columns 91 .. 228.
  EXPECT_NEAR(focal_px(o), 277.128, 1e-3);
  for (std::uint32_t u = 0; u < img.width; ++u) {
    const bool wall = u >= 91 && u <= 228;
    EXPECT_EQ(hits[u].kind == ColumnHit::Kind::wall, wall) << "column " << u;
    if (wall) {
      EXPECT_NEAR(hits[u].depth_m, 2.0, 1e-9) << "column " << u;
    }
  }
  // Rows: the top (1 m) at 120 - f x 0.5 / 2 = 50.72, the foot at
  // 120 + f x 0.5 / 2 = 189.28: rows 51 .. 188 are wall in column 160.
  const Rgb wall = img.at(160, 120);
  EXPECT_EQ(img.at(160, 51), wall);
  EXPECT_EQ(img.at(160, 188), wall);
  EXPECT_NE(img.at(160, 50), wall);   // sky above it
  EXPECT_NE(img.at(160, 189), wall);  // floor below it
  EXPECT_NE(img.at(90, 120), wall);   // beside it
  EXPECT_NE(img.at(229, 120), wall);
  // Facing the camera square on, 2 m into 20 m of fog: the wall colour
  // (200, 190, 170) a tenth of the way to the fog (180, 180, 180).
  EXPECT_EQ(wall, (Rgb{198, 189, 171}));
  // Above the horizon with nothing there: sky, lighter towards the horizon.
  EXPECT_LT(img.at(10, 5)[0], img.at(10, 110)[0]);
}

TEST(SimCamera, ACylinderAndADeterministicImage) {
  World w;
  w.name = "one cylinder";
  w.circles = {Circle{{3.2, 0.0}, 0.5}};  // 3 m ahead of the eye to its centre: the near face at 2.5 m
  CameraOptions o;
  RgbImage a, b;
  std::vector<ColumnHit> hits;
  render_camera(w, Pose{0.0, 0.0, 0.0}, o, a, &hits);
  render_camera(w, Pose{0.0, 0.0, 0.0}, o, b);
  EXPECT_EQ(a.rgb, b.rgb);
  ASSERT_EQ(hits[160].kind, ColumnHit::Kind::circle);
  EXPECT_NEAR(hits[160].depth_m, 2.5, 1e-3);
  EXPECT_EQ(hits[0].kind, ColumnHit::Kind::none);
  // Turned by 90 degrees the cylinder is out of view.
  render_camera(w, Pose{0.0, 0.0, std::acos(-1.0) / 2.0}, o, a, &hits);
  for (const auto& h : hits) EXPECT_EQ(h.kind, ColumnHit::Kind::none);
}

}  // namespace
}  // namespace sim
