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
  return std::max({std::abs(p[0] - colour.r), std::abs(p[1] - colour.g),
                   std::abs(p[2] - colour.b)});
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
