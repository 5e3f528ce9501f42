#pragma once
// Helpers shared by the renderer tests: scenes with known geometry and pixel comparisons.

#include <algorithm>
#include <array>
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

// The elements of `world` the picture does not show where the layout puts them: an arena side or a
// wall with (at least half) the wall colour (within a pixel) at fewer than `min_fraction` of its points every
// 2 px, a disc or polygon whose rim does not, or whose inside (a ring at half the radius, the
// points halfway from the centroid to the corners) does not show the obstacle fill there. A
// fraction, because paths and footprints are drawn over the world. Names, "arena (left)" etc.
inline std::vector<std::string> MissingWorld(const Image& image, const Layout& layout, const World& world,
                                             double min_fraction = 0.9) {
  std::vector<std::string> missing;
  auto in_image = [&](std::array<double, 2> p) {
    return p[0] >= 0 && p[1] >= 0 && p[0] < image.width_px && p[1] < image.height_px;
  };
  auto wall_at = [&](double x_m, double y_m) {
    const auto p = layout.to_pixel(x_m, y_m);
    // 60: at least half covered by the wall colour, over the fill or the background (an outline
    // 1.1 px wide at 600 px, anti-aliased, may cover no pixel fully).
    return in_image(p) && NearestColourDistance(image, static_cast<int>(p[0]), static_cast<int>(p[1]), style::wall) <= 60;
  };
  auto fill_at = [&](double x_m, double y_m) {
    const auto p = layout.to_pixel(x_m, y_m);
    return in_image(p) && ColourDistance(image, static_cast<int>(p[0]), static_cast<int>(p[1]), style::obstacle) <= 3;
  };
  auto segment_shown = [&](std::array<double, 2> a, std::array<double, 2> b) {
    const double length_px = std::hypot(b[0] - a[0], b[1] - a[1]) * layout.to_pixel.scale_px_per_m;
    const int points = std::max(2, static_cast<int>(length_px / 2));
    int shown = 0;
    for (int k = 0; k < points; ++k) {
      const double f = (k + 0.5) / points;
      shown += wall_at(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])) ? 1 : 0;
    }
    return shown >= min_fraction * points;
  };
  auto fraction_ok = [&](int shown, int points) { return shown >= min_fraction * points; };
  if (world.arena_m) {
    const auto [x0, y0, x1, y1] = *world.arena_m;
    if (!segment_shown({x0, y0}, {x0, y1})) missing.push_back("arena (left)");
    if (!segment_shown({x1, y0}, {x1, y1})) missing.push_back("arena (right)");
    if (!segment_shown({x0, y0}, {x1, y0})) missing.push_back("arena (bottom)");
    if (!segment_shown({x0, y1}, {x1, y1})) missing.push_back("arena (top)");
  }
  for (const WorldSegment& wall : world.walls) {
    if (!segment_shown(wall.from_m, wall.to_m)) missing.push_back(wall.name);
  }
  constexpr double kTwoPi = 6.283185307179586;
  for (const WorldDisc& disc : world.discs) {
    int rim = 0, inside = 0;
    constexpr int kPoints = 64;
    for (int k = 0; k < kPoints; ++k) {
      const double a = kTwoPi * k / kPoints;
      rim += wall_at(disc.centre_m[0] + disc.radius_m * std::cos(a), disc.centre_m[1] + disc.radius_m * std::sin(a)) ? 1 : 0;
      inside += fill_at(disc.centre_m[0] + 0.5 * disc.radius_m * std::cos(a),
                        disc.centre_m[1] + 0.5 * disc.radius_m * std::sin(a)) ? 1 : 0;
    }
    if (!fraction_ok(rim, kPoints) || !fraction_ok(inside, kPoints)) missing.push_back(disc.name);
  }
  for (const WorldPolygon& polygon : world.polygons) {
    std::array<double, 2> centroid{0, 0};
    for (const auto& c : polygon.corners_m) {
      centroid[0] += c[0] / static_cast<double>(polygon.corners_m.size());
      centroid[1] += c[1] / static_cast<double>(polygon.corners_m.size());
    }
    bool shown = true;
    int inside = 0;
    for (std::size_t k = 0; k < polygon.corners_m.size(); ++k) {
      const auto& a = polygon.corners_m[k];
      const auto& b = polygon.corners_m[(k + 1) % polygon.corners_m.size()];
      shown = shown && segment_shown(a, b);
      inside += fill_at(0.5 * (centroid[0] + a[0]), 0.5 * (centroid[1] + a[1])) ? 1 : 0;
    }
    // The halfway points are inside for a convex polygon (the simulation's obstacles are).
    if (!shown || !fraction_ok(inside, static_cast<int>(polygon.corners_m.size()))) missing.push_back(polygon.name);
  }
  return missing;
}

// Whether the layout's window holds every element of the world.
inline bool WindowHoldsWorld(const Layout& layout, const World& world) {
  const auto& w = layout.window_m;
  auto holds = [&](double x, double y) { return x >= w[0] && x <= w[2] && y >= w[1] && y <= w[3]; };
  bool all = true;
  if (world.arena_m) {
    const auto [x0, y0, x1, y1] = *world.arena_m;
    all = all && holds(x0, y0) && holds(x1, y1);
  }
  for (const WorldSegment& wall : world.walls) all = all && holds(wall.from_m[0], wall.from_m[1]) && holds(wall.to_m[0], wall.to_m[1]);
  for (const WorldDisc& d : world.discs) {
    all = all && holds(d.centre_m[0] - d.radius_m, d.centre_m[1] - d.radius_m) &&
          holds(d.centre_m[0] + d.radius_m, d.centre_m[1] + d.radius_m);
  }
  for (const WorldPolygon& p : world.polygons) {
    for (const auto& c : p.corners_m) all = all && holds(c[0], c[1]);
  }
  return all;
}

}  // namespace twomr::render::testing
