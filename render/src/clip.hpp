#pragma once
// Liang-Barsky line clipping, for the stroke mesher (mesh.cpp) and the occupancy grid
// (occupancy.cpp), which clip segments of their own point types to their own rectangles.

#include <algorithm>

namespace twomr::render::detail {

// The part t in [*t0, *t1] of the segment a + t (b - a), 0 <= t <= 1, inside the rectangle
// [x0, x1] x [y0, y1] (pixels), or false if none of it is inside.
template <class Point>
bool ClipSegment(Point a, Point b, double x0, double y0, double x1, double y1, double* t0, double* t1) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - x0, x1 - a.x, a.y - y0, y1 - a.y};
  double lo = 0, hi = 1;
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0) {
      if (q[k] < 0) return false;
      continue;
    }
    const double t = q[k] / p[k];
    if (p[k] < 0) {
      lo = std::max(lo, t);
    } else {
      hi = std::min(hi, t);
    }
    if (lo > hi) return false;
  }
  *t0 = lo;
  *t1 = hi;
  return true;
}

}  // namespace twomr::render::detail
