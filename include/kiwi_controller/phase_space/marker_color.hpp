// The colour of an rviz marker, shared by the phase-space and friction marker builders.
#pragma once

#include <std_msgs/ColorRGBA.h>

namespace kiwi_controller {

/// Red, green, blue, alpha in [0, 1].
inline std_msgs::ColorRGBA rgba(float r, float g, float b, float a) {
  std_msgs::ColorRGBA c;
  c.r = r;
  c.g = g;
  c.b = b;
  c.a = a;
  return c;
}

}  // namespace kiwi_controller
