#pragma once
// Helpers shared by the renderer tests: scenes with known geometry and pixel comparisons.

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace twomr::render::testing {

// Largest channel difference between a pixel and a colour.
inline int ColourDistance(const Image& image, int x, int y, Rgb colour) {
  const std::uint8_t* p = image.at(x, y);
  return std::max(
      {std::abs(p[0] - colour.r), std::abs(p[1] - colour.g), std::abs(p[2] - colour.b)});
}

// Smallest ColourDistance in the (2r+1)^2 pixels around (x, y): for thin features (a 1.5-px
// outline) whose exact world point may sit at a pixel's corner and only partly cover it.
inline int NearestColourDistance(const Image& image, int x, int y, Rgb colour, int r = 1) {
  int best = 255;
  for (int dy = -r; dy <= r; ++dy) {
    for (int dx = -r; dx <= r; ++dx) {
      const int px = x + dx, py = y + dy;
      if (px < 0 || py < 0 || px >= image.width_px || py >= image.height_px) continue;
      best = std::min(best, ColourDistance(image, px, py, colour));
    }
  }
  return best;
}

inline Rgb PixelAt(const Image& image, int x, int y) {
  const std::uint8_t* p = image.at(x, y);
  return Rgb{p[0], p[1], p[2]};
}

// Samples along a straight line from (x0, y0) to (x1, y1), heading along the line.
inline RobotTrack StraightTrack(std::string id, double x0, double y0, double x1, double y1,
                                int samples = 201) {
  RobotTrack track;
  track.id = std::move(id);
  const double heading = std::atan2(y1 - y0, x1 - x0);
  for (int k = 0; k < samples; ++k) {
    const double f = samples > 1 ? static_cast<double>(k) / (samples - 1) : 0.0;
    track.x_m.push_back(x0 + f * (x1 - x0));
    track.y_m.push_back(y0 + f * (y1 - y0));
    track.theta_rad.push_back(heading);
  }
  return track;
}

// A pixel counts as "empty" when it shows the background or a grid line.
inline bool IsEmptyPixel(const Image& image, int x, int y) {
  return ColourDistance(image, x, y, style::background) <= 2 ||
         ColourDistance(image, x, y, style::grid) <= 2;
}

}  // namespace twomr::render::testing
