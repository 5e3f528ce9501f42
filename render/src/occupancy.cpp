#include "occupancy.hpp"

#include <algorithm>
#include <cmath>

#include "clip.hpp"

namespace twomr::render::detail {
namespace {

// The part of a->b inside [x0, x1] x [y0, y1], or false if none.
bool Clip(PointPx& a, PointPx& b, double x0, double y0, double x1, double y1) {
  double lo = 0, hi = 1;
  if (!ClipSegment(a, b, x0, y0, x1, y1, &lo, &hi)) return false;
  const double dx = b.x - a.x, dy = b.y - a.y;
  const PointPx start = a;
  a = {start.x + lo * dx, start.y + lo * dy};
  b = {start.x + hi * dx, start.y + hi * dy};
  return true;
}

}  // namespace

Occupancy::Occupancy(const PixelRect& area, double cell_px) : area_(area), cell_px_(cell_px) {
  columns_ = std::max(1, static_cast<int>(std::ceil((area.x1_px - area.x0_px) / cell_px)));
  rows_ = std::max(1, static_cast<int>(std::ceil((area.y1_px - area.y0_px) / cell_px)));
  taken_.assign(static_cast<std::size_t>(columns_) * rows_, 0);
}

int Occupancy::column_of(double x_px) const {
  return static_cast<int>(std::clamp(std::floor((x_px - area_.x0_px) / cell_px_), -1.0,
                                     static_cast<double>(columns_)));
}

int Occupancy::row_of(double y_px) const {
  return static_cast<int>(
      std::clamp(std::floor((y_px - area_.y0_px) / cell_px_), -1.0, static_cast<double>(rows_)));
}

void Occupancy::take(int column, int row) {
  if (column < 0 || row < 0 || column >= columns_ || row >= rows_) return;
  taken_[static_cast<std::size_t>(row) * columns_ + column] = 1;
}

void Occupancy::take_span(int row, double x0_px, double x1_px) {
  if (row < 0 || row >= rows_ || !(x1_px >= x0_px)) return;
  const int c0 = std::max(0, column_of(x0_px)), c1 = std::min(columns_ - 1, column_of(x1_px));
  std::uint8_t* line = taken_.data() + static_cast<std::size_t>(row) * columns_;
  for (int column = c0; column <= c1; ++column) line[column] = 1;
}

void Occupancy::mark_disc(PointPx c, double r) {
  if (!(r > 0) || !std::isfinite(c.x) || !std::isfinite(c.y)) return;
  const int r0 = std::max(0, row_of(c.y - r)), r1 = std::min(rows_ - 1, row_of(c.y + r));
  for (int row = r0; row <= r1; ++row) {
    // The disc's widest extent within the row's band.
    const double y0 = area_.y0_px + row * cell_px_, y1 = y0 + cell_px_;
    const double dy = c.y < y0 ? y0 - c.y : (c.y > y1 ? c.y - y1 : 0.0);
    if (dy > r) continue;
    const double half = std::sqrt(r * r - dy * dy);
    take_span(row, c.x - half, c.x + half);
  }
}

void Occupancy::mark_segment(PointPx a, PointPx b, double half_width) {
  if (!(half_width > 0)) return;
  const double reach = half_width + cell_px_;
  if (!Clip(a, b, area_.x0_px - reach, area_.y0_px - reach, area_.x1_px + reach,
            area_.y1_px + reach)) {
    return;
  }
  // Row by row: the part of the segment within half_width of the row's band, widened by
  // half_width on both sides (a superset of the capsule, tight for thin strokes).
  const double y_lo = std::min(a.y, b.y) - half_width, y_hi = std::max(a.y, b.y) + half_width;
  const int r0 = std::max(0, row_of(y_lo)), r1 = std::min(rows_ - 1, row_of(y_hi));
  const double dy = b.y - a.y;
  for (int row = r0; row <= r1; ++row) {
    const double band0 = area_.y0_px + row * cell_px_ - half_width;
    const double band1 = band0 + cell_px_ + 2 * half_width;
    double t0 = 0, t1 = 1;
    if (dy != 0) {
      t0 = (band0 - a.y) / dy;
      t1 = (band1 - a.y) / dy;
      if (t0 > t1) std::swap(t0, t1);
      t0 = std::max(t0, 0.0);
      t1 = std::min(t1, 1.0);
      if (t0 > t1) continue;
    } else if (a.y < band0 || a.y > band1) {
      continue;
    }
    const double xa = a.x + t0 * (b.x - a.x), xb = a.x + t1 * (b.x - a.x);
    take_span(row, std::min(xa, xb) - half_width, std::max(xa, xb) + half_width);
  }
}

void Occupancy::mark_polygon(const std::vector<PointPx>& corners, double edge_half_width) {
  const std::size_t n = corners.size();
  if (n < 3) return;
  // Cells whose centre is inside (even-odd, one scan line per row)...
  std::vector<double> crossings;
  for (int row = 0; row < rows_; ++row) {
    const double y = area_.y0_px + (row + 0.5) * cell_px_;
    crossings.clear();
    for (std::size_t i = 0; i < n; ++i) {
      const PointPx p = corners[i], q = corners[(i + 1) % n];
      if ((p.y <= y) != (q.y <= y)) crossings.push_back(p.x + (y - p.y) / (q.y - p.y) * (q.x - p.x));
    }
    std::sort(crossings.begin(), crossings.end());
    for (std::size_t k = 0; k + 1 < crossings.size(); k += 2) {
      const double from = std::max(crossings[k], area_.x0_px - cell_px_);
      const double to = std::min(crossings[k + 1], area_.x1_px + cell_px_);
      for (int column = std::max(0, column_of(from)); column <= std::min(columns_ - 1, column_of(to));
           ++column) {
        take(column, row);
      }
    }
  }
  // ...and every cell an edge reaches, so thin polygons are not missed between cell centres.
  for (std::size_t i = 0; i < n; ++i) mark_segment(corners[i], corners[(i + 1) % n], edge_half_width);
}

void Occupancy::mark_rect(const PixelRect& box) {
  const int c0 = std::max(0, column_of(box.x0_px)), c1 = std::min(columns_ - 1, column_of(box.x1_px));
  const int r0 = std::max(0, row_of(box.y0_px)), r1 = std::min(rows_ - 1, row_of(box.y1_px));
  for (int row = r0; row <= r1; ++row) {
    for (int column = c0; column <= c1; ++column) take(column, row);
  }
}

void Occupancy::finish() {
  const std::size_t stride = static_cast<std::size_t>(columns_) + 1;
  sums_.assign(stride * (static_cast<std::size_t>(rows_) + 1), 0);
  for (int row = 0; row < rows_; ++row) {
    std::uint32_t line = 0;
    for (int column = 0; column < columns_; ++column) {
      line += taken_[static_cast<std::size_t>(row) * columns_ + column];
      sums_[(row + 1) * stride + column + 1] = sums_[row * stride + column + 1] + line;
    }
  }
}

bool Occupancy::is_free(const PixelRect& box) const {
  const int c0 = std::max(0, column_of(box.x0_px)), c1 = std::min(columns_ - 1, column_of(box.x1_px));
  const int r0 = std::max(0, row_of(box.y0_px)), r1 = std::min(rows_ - 1, row_of(box.y1_px));
  if (c0 > c1 || r0 > r1) return true;
  const std::size_t stride = static_cast<std::size_t>(columns_) + 1;
  const std::uint32_t total = sums_[(r1 + 1) * stride + c1 + 1] - sums_[r0 * stride + c1 + 1] -
                              sums_[(r1 + 1) * stride + c0] + sums_[r0 * stride + c0];
  return total == 0;
}

}  // namespace twomr::render::detail
