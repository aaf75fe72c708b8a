#pragma once
// The simulated image module (issue 30): a pinhole camera on the robot,
// rendered from the world by casting one ray per pixel column (the world
// is flat walls and upright cylinders on a flat floor, so a column's
// nearest hit fixes everything the column shows). Pure and deterministic:
// the same world, pose and options give the same bytes; no noise yet.
//
// Heights and colours: the world file has neither, so every wall has
// CameraOptions::wall_height_m and wall colour, every circle circle_height_m
// and circle colour (walls are shaded by the angle they are seen at, so
// corners show); the floor is a checkerboard of floor_tile_m, the sky above
// the horizon a gradient. Things beyond max_depth_m fade into the fog colour.

#include <array>
#include <cstdint>
#include <vector>

#include "sim/geometry.hpp"
#include "sim/world.hpp"

namespace sim {

/// An RGB colour, 8 bits per channel.
using Rgb = std::array<std::uint8_t, 3>;

struct CameraOptions {
  std::uint32_t width = 320;     ///< [px]
  std::uint32_t height = 240;    ///< [px]
  double hfov_deg = 60.0;        ///< [deg] horizontal field of view, in (0, 170)
  double mount_forward_m = 0.2;  ///< [m] ahead of the body centre
  double mount_height_m = 0.5;   ///< [m] above the floor (optical axis level: the horizon is the middle row)
  double max_depth_m = 20.0;     ///< [m] fog: farther is the fog colour
  double wall_height_m = 1.0;    ///< [m] every wall
  double circle_height_m = 0.8;  ///< [m] every circle
  double floor_tile_m = 0.5;     ///< [m] checkerboard tile
  Rgb wall_rgb{200, 190, 170};
  Rgb circle_rgb{60, 110, 200};
  Rgb floor_rgb{120, 100, 80};
  Rgb floor_alt_rgb{100, 82, 64};
  Rgb sky_rgb{150, 190, 235};
  Rgb fog_rgb{180, 180, 180};
};

/// What each pixel column hit (for tests and depth output).
struct ColumnHit {
  enum class Kind : std::uint8_t { none, wall, circle } kind = Kind::none;
  double depth_m = 0.0;  ///< [m] along the optical axis (the pinhole's z)
  std::size_t index = 0; ///< wall or circle index in the world
};

/// One rendered image: RGB24, row-major, top row first.
struct RgbImage {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<std::uint8_t> rgb;  ///< width * height * 3 bytes
  [[nodiscard]] Rgb at(std::uint32_t x, std::uint32_t y) const noexcept {
    const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
  }
};

/// The focal length in pixels of `o` (width / 2 / tan(hfov / 2)).
[[nodiscard]] double focal_px(const CameraOptions& o) noexcept;

/// Renders what the camera on a robot at `pose` sees. `out` is resized
/// once (reused after that: no allocation per frame at a fixed size);
/// `hits` (optional) gets one entry per column.
void render_camera(const World& world, const Pose& pose, const CameraOptions& options, RgbImage& out,
                   std::vector<ColumnHit>* hits = nullptr);

}  // namespace sim
