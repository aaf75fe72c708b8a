#pragma once
// The teleop settings the rcss input tests share (joystick, evdev, keyboard,
// drive loop): the paper robot's wheel geometry, modest limits, and by
// default a 0.1 deadzone with a linear response. One definition, so the
// sources of a unity batch do not each define their own.

#include "rcss/teleop_mapping.hpp"

namespace rcss::test {

inline TeleopConfig teleop_test_config(AxisShaping shaping = {0.1, 0.0}) {
  TeleopConfig c;
  c.geometry = {0.08, 0.40};
  c.limits = {0.5, 1.5, 8.0};
  c.shaping = shaping;
  return c;
}

}  // namespace rcss::test
