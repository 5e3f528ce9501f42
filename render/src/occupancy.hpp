#pragma once
// Which parts of the plot the drawing covers, on a grid of small square cells, so the legend and
// the scale bar can be put where the scene is empty. Shapes are marked conservatively (a cell is
// taken when any part of a shape may reach into it), in final-image pixels; queries ask whether
// a box touches any taken cell, in constant time (a summed-area table).

#include <cstdint>
#include <vector>

#include "twomr/render/renderer.hpp"

namespace twomr::render::detail {

struct PointPx {
  double x = 0, y = 0;
};

class Occupancy {
 public:
  // The grid covers `area` (the plot) with cells of `cell_px` (> 0).
  Occupancy(const PixelRect& area, double cell_px);

  void mark_disc(PointPx centre, double radius_px);
  // Every point within half_width_px of the segment a-b.
  void mark_segment(PointPx a, PointPx b, double half_width_px);
  // The inside of a closed polygon (even-odd rule, cell centres), plus its edges.
  void mark_polygon(const std::vector<PointPx>& corners, double edge_half_width_px);
  void mark_rect(const PixelRect& box);

  // Call after marking, before is_free.
  void finish();
  // True when no taken cell touches the box (which may reach outside the grid).
  bool is_free(const PixelRect& box) const;

 private:
  void take(int column, int row);
  void take_span(int row, double x0_px, double x1_px);  // the cells of the row from x0 to x1
  int column_of(double x_px) const;
  int row_of(double y_px) const;

  PixelRect area_;
  double cell_px_;
  int columns_ = 0, rows_ = 0;
  std::vector<std::uint8_t> taken_;
  std::vector<std::uint32_t> sums_;  // (columns_ + 1) x (rows_ + 1) summed-area table
};

}  // namespace twomr::render::detail
