#pragma once
// The world the camera tests render: one wall 2.2 m ahead of a robot at the
// origin facing +x, 1 m wide, so it fills the middle of the picture.

#include "sim/world.hpp"

namespace camera_test {

inline sim::World one_wall() {
  sim::World w;
  w.name = "one wall";
  w.walls = {sim::Segment{{2.2, -0.5}, {2.2, 0.5}}};
  return w;
}

}  // namespace camera_test
