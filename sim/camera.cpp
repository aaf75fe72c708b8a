#include "sim/camera.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sim {

namespace {

Rgb mix(const Rgb& a, const Rgb& b, double k) noexcept {
  // k = 0: a, k = 1: b.
  Rgb out{};
  for (std::size_t i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::lround(a[i] + (b[i] - a[i]) * k));
  return out;
}

Rgb scaled(const Rgb& c, double k) noexcept {
  Rgb out{};
  for (std::size_t i = 0; i < 3; ++i) out[i] = static_cast<std::uint8_t>(std::lround(std::clamp(c[i] * k, 0.0, 255.0)));
  return out;
}

void put(RgbImage& img, std::uint32_t x, std::uint32_t y, const Rgb& c) noexcept {
  const std::size_t i = (static_cast<std::size_t>(y) * img.width + x) * 3;
  img.rgb[i] = c[0];
  img.rgb[i + 1] = c[1];
  img.rgb[i + 2] = c[2];
}

}  // namespace

double focal_px(const CameraOptions& o) noexcept {
  return o.width / 2.0 / std::tan(o.hfov_deg * std::numbers::pi / 360.0);
}

void render_camera(const World& world, const Pose& pose, const CameraOptions& o, RgbImage& out,
                   std::vector<ColumnHit>* hits) {
  out.width = o.width;
  out.height = o.height;
  out.rgb.resize(static_cast<std::size_t>(o.width) * o.height * 3);
  if (hits != nullptr) hits->assign(o.width, ColumnHit{});
  const double f = focal_px(o);
  const Vec2 forward = unit(pose.heading_rad);
  const Vec2 left{-forward.y, forward.x};
  const Vec2 eye = Vec2{pose.x_m, pose.y_m} + o.mount_forward_m * forward;
  const double cx = o.width / 2.0;
  const double cy = o.height / 2.0;  // the horizon: the optical axis is level

  // What does not depend on the column, once per row: the sky's colour,
  // and for the floor the depth it is seen at and its two tile colours
  // already fogged (per pixel only the tile's parity is left to find).
  struct Row {
    bool floor = false;
    double z = 0.0;  // [m] floor depth seen by this row
    Rgb sky{}, tile{}, tile_alt{};
  };
  // Reused between frames of one thread: no allocation per frame at a fixed size.
  thread_local std::vector<Row> rows;
  rows.resize(o.height);
  for (std::uint32_t v = 0; v < o.height; ++v) {
    const double row = v + 0.5;
    Row& r = rows[v];
    if (row < cy) {
      r.sky = mix(o.sky_rgb, o.fog_rgb, row / cy);  // lighter towards the horizon
      continue;
    }
    r.z = f * o.mount_height_m / std::max(1e-9, row - cy);
    if (r.z >= o.max_depth_m) {
      r.sky = o.fog_rgb;
      continue;
    }
    r.floor = true;
    r.tile = mix(o.floor_rgb, o.fog_rgb, r.z / o.max_depth_m);
    r.tile_alt = mix(o.floor_alt_rgb, o.fog_rgb, r.z / o.max_depth_m);
  }

  for (std::uint32_t u = 0; u < o.width; ++u) {
    // The ray through the centre of pixel column u (x right in the image =
    // -y left in the robot frame).
    const double lateral = (cx - (u + 0.5)) / f;  // [m left per m forward]
    const Vec2 dir_raw = forward + lateral * left;
    const double len = norm(dir_raw);
    const Vec2 dir = (1.0 / len) * dir_raw;
    ColumnHit hit;
    double t_best = kNoHit;
    for (std::size_t i = 0; i < world.walls.size(); ++i) {
      const double t = ray_distance(eye, dir, world.walls[i]);
      if (t < t_best) {
        t_best = t;
        hit = ColumnHit{ColumnHit::Kind::wall, 0.0, i};
      }
    }
    for (std::size_t i = 0; i < world.circles.size(); ++i) {
      const double t = ray_distance(eye, dir, world.circles[i]);
      if (t < t_best) {
        t_best = t;
        hit = ColumnHit{ColumnHit::Kind::circle, 0.0, i};
      }
    }
    const double depth = t_best / len;  // along the optical axis: the pinhole divides by it
    double top_row = cy, bottom_row = cy;  // rows the object covers [top, bottom)
    Rgb obj{};
    if (hit.kind != ColumnHit::Kind::none && depth > 1e-6 && depth < o.max_depth_m) {
      hit.depth_m = depth;
      const double h = hit.kind == ColumnHit::Kind::wall ? o.wall_height_m : o.circle_height_m;
      top_row = cy - f * (h - o.mount_height_m) / depth;
      bottom_row = cy + f * o.mount_height_m / depth;
      // Lambert-like shading by the angle the surface is seen at, so walls
      // meeting at a corner differ; then fog by depth.
      Vec2 normal{};
      if (hit.kind == ColumnHit::Kind::wall) {
        const Segment& s = world.walls[hit.index];
        const Vec2 d = s.b - s.a;
        normal = (1.0 / std::max(1e-12, norm(d))) * Vec2{-d.y, d.x};
      } else {
        const Vec2 p = eye + t_best * dir;
        const Vec2 d = p - world.circles[hit.index].centre;
        normal = (1.0 / std::max(1e-12, norm(d))) * d;
      }
      const double facing = std::abs(dot(normal, dir));
      const Rgb base = hit.kind == ColumnHit::Kind::wall ? o.wall_rgb : o.circle_rgb;
      obj = mix(scaled(base, 0.55 + 0.45 * facing), o.fog_rgb, std::clamp(depth / o.max_depth_m, 0.0, 1.0));
    } else {
      hit = ColumnHit{};
    }
    if (hits != nullptr) (*hits)[u] = hit;

    const Vec2 ray_floor = forward + lateral * left;  // floor point per metre of depth
    const double inv_tile = 1.0 / o.floor_tile_m;
    for (std::uint32_t v = 0; v < o.height; ++v) {
      const double row = v + 0.5;
      const Row& r = rows[v];
      if (hit.kind != ColumnHit::Kind::none && row >= top_row && row < bottom_row) {
        put(out, u, v, obj);
      } else if (!r.floor) {
        put(out, u, v, r.sky);
      } else {
        // The floor point this pixel sees, on a checkerboard.
        const Vec2 p = eye + r.z * ray_floor;
        const long ix = static_cast<long>(std::floor(p.x * inv_tile));
        const long iy = static_cast<long>(std::floor(p.y * inv_tile));
        put(out, u, v, ((ix + iy) & 1) == 0 ? r.tile : r.tile_alt);
      }
    }
  }
}

}  // namespace sim
