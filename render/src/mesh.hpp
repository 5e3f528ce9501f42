#pragma once
// Triangles with per-vertex colour, built on the CPU in supersampled image coordinates (x right,
// y down, 1 unit = 1 supersampled pixel) and drawn with one glDrawArrays(GL_TRIANGLES) per layer.
// Strokes (polylines, rings, segments) are turned into triangles here rather than with
// glLineWidth, so their width is exact at any angle and no backend's wide-line rules matter.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "twomr/render/scene.hpp"

namespace twomr::render::detail {

struct Vertex {
  float x, y;  // supersampled pixels
  std::uint8_t r, g, b, a;
};
static_assert(sizeof(Vertex) == 12, "Vertex is handed to glVertexPointer/glColorPointer");

struct Point {
  double x = 0, y = 0;
};

struct Rgba {
  std::uint8_t r = 0, g = 0, b = 0, a = 255;
};
inline Rgba Opaque(Rgb c) { return {c.r, c.g, c.b, 255}; }
inline Rgba WithAlpha(Rgb c, std::uint8_t a) { return {c.r, c.g, c.b, a}; }

class Mesh {
 public:
  void triangle(Point a, Point b, Point c, Rgba colour);
  void quad(Point a, Point b, Point c, Point d, Rgba colour);  // a-b-c-d around the edge
  void rect(double x0, double y0, double x1, double y1, Rgba colour);
  // Rectangle centred at `centre`, half-sizes along unit `axis` and its normal.
  void oriented_rect(Point centre, Point axis, double half_along, double half_across, Rgba colour);
  void disc(Point centre, double radius, Rgba colour);
  void ring(Point centre, double radius, double width, Rgba colour);
  void segment(Point a, Point b, double width, Rgba colour);  // butt ends
  // A stroke through the points: mitred joins up to a 60-degree turn, round joins beyond.
  // Clipped to `clip` (x0, y0, x1, y1) first, so far-off points never reach float precision.
  void polyline(std::span<const Point> points, double width, Rgba colour,
                const std::array<double, 4>& clip);
  // The same stroke in dashes `on` long with gaps `off` long (supersampled px), the pattern
  // starting afresh at the first point and wherever the path re-enters the clip rectangle.
  void dashed_polyline(std::span<const Point> points, double width, Rgba colour,
                       const std::array<double, 4>& clip, double on, double off);
  // A filled simple polygon (any winding), clipped to `clip` first. Self-intersecting outlines
  // are filled approximately (a fan), never rejected.
  void polygon(std::span<const Point> corners, Rgba colour, const std::array<double, 4>& clip);

  const std::vector<Vertex>& vertices() const { return vertices_; }
  // Empties the mesh but keeps its memory, so a thread that draws many pictures stops
  // allocating (and page-faulting) after the first.
  void clear() { vertices_.clear(); }

 private:
  void vertex(Point p, Rgba colour);
  void stroke_run(std::span<const Point> run, double width, Rgba colour);
  // Clips and simplifies the path and hands each visible piece to `draw`.
  template <class Draw>
  void clipped_runs(std::span<const Point> points, const std::array<double, 4>& clip, Draw&& draw);
  std::vector<Vertex> vertices_;
  std::vector<Point> dash_;       // scratch of dashed_polyline()
  std::vector<Point> run_;        // scratch of polyline()
  std::vector<Point> direction_;  // scratch of stroke_run()
};

// Number of straight pieces for a circle of this radius (pixels): smooth and not wasteful.
int CircleSegments(double radius_px);

}  // namespace twomr::render::detail
