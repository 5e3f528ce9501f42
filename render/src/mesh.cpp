#include "mesh.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "clip.hpp"

namespace twomr::render::detail {
namespace {

Point operator+(Point a, Point b) { return {a.x + b.x, a.y + b.y}; }
Point operator-(Point a, Point b) { return {a.x - b.x, a.y - b.y}; }
Point operator*(Point a, double s) { return {a.x * s, a.y * s}; }
double Dot(Point a, Point b) { return a.x * b.x + a.y * b.y; }
double Length(Point a) { return std::hypot(a.x, a.y); }
Point Normalised(Point a) {
  const double length = Length(a);
  return length > 0 ? a * (1.0 / length) : Point{1, 0};
}
Point LeftNormal(Point direction) { return {-direction.y, direction.x}; }

// Points closer than this (supersampled px) to the previous kept one add nothing visible.
constexpr double kMinStep_px = 0.5;
// A simplified stroke stays within this distance (supersampled px) of every sample.
constexpr double kSimplifyTolerance_px = 0.25;

// Sleeve fitting (Zhao & Saalfeld): from an anchor, keep extending the segment while every
// skipped point stays within `tolerance` of the ray to the current end and no point lies behind
// a farther one (which would mean the path doubled back). O(n); a sampled path is smooth at the
// pixel scale, so this removes most vertices (a 200-px arc needs one every ~20 px, not every 1).
void Simplify(std::vector<Point>& run, double tolerance) {
  if (run.size() < 3) return;
  std::size_t out = 1;
  std::size_t anchor = 0;
  std::size_t i = 1;
  while (i < run.size()) {
    const Point a = run[anchor];
    double lo = -std::numbers::pi, hi = std::numbers::pi, farthest = 0;
    Point reference{0, 0};
    bool have_reference = false;
    std::size_t last_ok = i;
    for (std::size_t j = i; j < run.size(); ++j) {
      const Point v = run[j] - a;
      const double distance = Length(v);
      if (distance + tolerance < farthest) break;  // doubled back
      if (distance > tolerance) {
        if (!have_reference) {
          reference = v * (1.0 / distance);
          have_reference = true;
        }
        const double angle = std::atan2(reference.x * v.y - reference.y * v.x, Dot(reference, v));
        if (angle < lo || angle > hi) break;
        const double spread = std::asin(tolerance / distance);
        lo = std::max(lo, angle - spread);
        hi = std::min(hi, angle + spread);
      }
      farthest = std::max(farthest, distance);
      last_ok = j;
    }
    run[out++] = run[last_ok];
    anchor = last_ok;
    i = last_ok + 1;
  }
  run.resize(out);
}

}  // namespace

int CircleSegments(double radius_px) {
  // Enough pieces that a chord never strays more than kSagitta_px from the true circle.
  constexpr double kSagitta_px = 0.2;
  if (!(radius_px > kSagitta_px)) return 8;
  const double half_angle = std::acos(1.0 - kSagitta_px / radius_px);
  const double pieces = std::ceil(std::numbers::pi / half_angle);
  return std::clamp(static_cast<int>(pieces), 8, 256);
}

void Mesh::vertex(Point p, Rgba c) {
  vertices_.push_back(Vertex{static_cast<float>(p.x), static_cast<float>(p.y), c.r, c.g, c.b, c.a});
}

void Mesh::triangle(Point a, Point b, Point c, Rgba colour) {
  vertex(a, colour);
  vertex(b, colour);
  vertex(c, colour);
}

void Mesh::quad(Point a, Point b, Point c, Point d, Rgba colour) {
  triangle(a, b, c, colour);
  triangle(a, c, d, colour);
}

void Mesh::rect(double x0, double y0, double x1, double y1, Rgba colour) {
  if (!(x1 > x0) || !(y1 > y0)) return;
  quad({x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}, colour);
}

void Mesh::oriented_rect(Point centre, Point axis, double half_along, double half_across,
                         Rgba colour) {
  const Point along = Normalised(axis) * half_along;
  const Point across = LeftNormal(Normalised(axis)) * half_across;
  quad(centre - along - across, centre + along - across, centre + along + across,
       centre - along + across, colour);
}

void Mesh::disc(Point centre, double radius, Rgba colour) {
  if (!(radius > 0)) return;
  const int n = CircleSegments(radius);
  Point previous{centre.x + radius, centre.y};
  for (int k = 1; k <= n; ++k) {
    const double angle = 2 * std::numbers::pi * k / n;
    const Point next{centre.x + radius * std::cos(angle), centre.y + radius * std::sin(angle)};
    triangle(centre, previous, next, colour);
    previous = next;
  }
}

void Mesh::ring(Point centre, double radius, double width, Rgba colour) {
  if (!(radius > 0) || !(width > 0)) return;
  const double outer = radius + 0.5 * width, inner = std::max(0.0, radius - 0.5 * width);
  const int n = CircleSegments(outer);
  for (int k = 0; k < n; ++k) {
    const double a0 = 2 * std::numbers::pi * k / n, a1 = 2 * std::numbers::pi * (k + 1) / n;
    const Point c0{std::cos(a0), std::sin(a0)}, c1{std::cos(a1), std::sin(a1)};
    quad(centre + c0 * inner, centre + c0 * outer, centre + c1 * outer, centre + c1 * inner,
         colour);
  }
}

void Mesh::segment(Point a, Point b, double width, Rgba colour) {
  const Point d = b - a;
  if (!(Length(d) > 0) || !(width > 0)) return;
  oriented_rect((a + b) * 0.5, d, 0.5 * Length(d), 0.5 * width, colour);
}

template <class Draw>
void Mesh::clipped_runs(std::span<const Point> points, const std::array<double, 4>& clip,
                        Draw&& draw) {
  if (points.size() < 2) return;
  std::vector<Point>& run = run_;
  run.clear();
  Point pending{};
  bool has_pending = false;
  const auto flush = [&] {
    if (has_pending && (run.empty() || Length(pending - run.back()) > 1e-6)) run.push_back(pending);
    has_pending = false;
    Simplify(run, kSimplifyTolerance_px);
    if (run.size() >= 2) draw(std::span<const Point>(run));
    run.clear();
  };
  const auto add = [&](Point q) {
    if (run.empty() || Length(q - run.back()) >= kMinStep_px) {
      run.push_back(q);
      has_pending = false;
    } else {
      pending = q;
      has_pending = true;
    }
  };
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Point a = points[i], b = points[i + 1];
    double t0 = 0, t1 = 1;
    if (!ClipSegment(a, b, clip[0], clip[1], clip[2], clip[3], &t0, &t1)) {
      flush();
      continue;
    }
    if (t0 > 0) flush();
    if (run.empty() && !has_pending) add(a + (b - a) * t0);
    add(a + (b - a) * t1);
    if (t1 < 1) flush();
  }
  flush();
}

void Mesh::polyline(std::span<const Point> points, double width, Rgba colour,
                    const std::array<double, 4>& clip) {
  if (!(width > 0)) return;
  clipped_runs(points, clip, [&](std::span<const Point> run) { stroke_run(run, width, colour); });
}

void Mesh::dashed_polyline(std::span<const Point> points, double width, Rgba colour,
                           const std::array<double, 4>& clip, double on, double off) {
  if (!(width > 0) || !(on > 0) || !(off >= 0)) return;
  clipped_runs(points, clip, [&](std::span<const Point> run) {
    std::vector<Point>& dash = dash_;
    dash.clear();
    bool drawing = true;
    double left_in_phase = on;  // of the current dash or gap
    dash.push_back(run[0]);
    for (std::size_t i = 0; i + 1 < run.size(); ++i) {
      Point a = run[i];
      const Point b = run[i + 1];
      double remaining = Length(b - a);
      const Point direction = Normalised(b - a);
      while (remaining > left_in_phase) {
        a = a + direction * left_in_phase;
        remaining -= left_in_phase;
        if (drawing) {
          dash.push_back(a);
          stroke_run(dash, width, colour);
          dash.clear();
        } else {
          dash.assign(1, a);
        }
        drawing = !drawing;
        left_in_phase = drawing ? on : off;
      }
      left_in_phase -= remaining;
      if (drawing) dash.push_back(b);
    }
    if (drawing && dash.size() >= 2) stroke_run(dash, width, colour);
  });
}

namespace {

double Cross(Point o, Point a, Point b) { return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x); }

// Sutherland-Hodgman against one side of the rectangle (`axis` 0: x, 1: y; keep >= or <= bound).
void ClipPolygonSide(std::vector<Point>& polygon, int axis, double bound, bool keep_above) {
  std::vector<Point> out;
  const auto value = [&](Point p) { return axis == 0 ? p.x : p.y; };
  const auto inside = [&](Point p) { return keep_above ? value(p) >= bound : value(p) <= bound; };
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Point p = polygon[i], q = polygon[(i + 1) % polygon.size()];
    const bool p_in = inside(p), q_in = inside(q);
    if (p_in) out.push_back(p);
    if (p_in != q_in) {
      const double t = (bound - value(p)) / (value(q) - value(p));
      out.push_back(p + (q - p) * t);
    }
  }
  polygon = std::move(out);
}

}  // namespace

void Mesh::polygon(std::span<const Point> corners, Rgba colour, const std::array<double, 4>& clip) {
  std::vector<Point> polygon(corners.begin(), corners.end());
  ClipPolygonSide(polygon, 0, clip[0], true);
  ClipPolygonSide(polygon, 0, clip[2], false);
  ClipPolygonSide(polygon, 1, clip[1], true);
  ClipPolygonSide(polygon, 1, clip[3], false);
  if (polygon.size() < 3) return;
  double twice_area = 0;
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    const Point p = polygon[i], q = polygon[(i + 1) % polygon.size()];
    twice_area += p.x * q.y - q.x * p.y;
  }
  const double orientation = twice_area >= 0 ? 1.0 : -1.0;
  // Ear clipping: cut off a convex corner whose triangle holds no other corner, until three
  // are left; a pass that finds no ear (a self-intersecting outline) ends in a fan.
  std::vector<std::size_t> left(polygon.size());
  for (std::size_t i = 0; i < left.size(); ++i) left[i] = i;
  while (left.size() > 3) {
    bool cut = false;
    const std::size_t n = left.size();
    for (std::size_t k = 0; k < n && !cut; ++k) {
      const Point a = polygon[left[(k + n - 1) % n]], b = polygon[left[k]], c = polygon[left[(k + 1) % n]];
      if (orientation * Cross(a, b, c) <= 0) continue;  // reflex or flat
      bool empty = true;
      for (std::size_t j = 0; j < n && empty; ++j) {
        if (j == k || j == (k + n - 1) % n || j == (k + 1) % n) continue;
        const Point p = polygon[left[j]];
        empty = !(orientation * Cross(a, b, p) >= 0 && orientation * Cross(b, c, p) >= 0 &&
                  orientation * Cross(c, a, p) >= 0);
      }
      if (!empty) continue;
      triangle(a, b, c, colour);
      left.erase(left.begin() + static_cast<std::ptrdiff_t>(k));
      cut = true;
    }
    if (!cut) break;
  }
  for (std::size_t k = 1; k + 1 < left.size(); ++k) {
    triangle(polygon[left[0]], polygon[left[k]], polygon[left[k + 1]], colour);
  }
}

void Mesh::stroke_run(std::span<const Point> run, double width, Rgba colour) {
  const double half = 0.5 * width;
  const std::size_t segments = run.size() - 1;
  std::vector<Point>& direction = direction_;
  direction.resize(segments);
  for (std::size_t j = 0; j < segments; ++j) direction[j] = Normalised(run[j + 1] - run[j]);
  Point normal = LeftNormal(direction[0]);
  Point left = run[0] + normal * half, right = run[0] - normal * half;
  for (std::size_t i = 1; i < segments; ++i) {
    const Point n_in = LeftNormal(direction[i - 1]), n_out = LeftNormal(direction[i]);
    if (Dot(direction[i - 1], direction[i]) >= 0.5) {
      // Turn of at most 60 degrees: a mitre, at most 1.155 half-widths long.
      const Point mitre = Normalised(n_in + n_out);
      const double length = half / std::max(Dot(mitre, n_out), 0.5);
      const Point next_left = run[i] + mitre * length, next_right = run[i] - mitre * length;
      quad(left, right, next_right, next_left, colour);
      left = next_left;
      right = next_right;
    } else {
      quad(left, right, run[i] - n_in * half, run[i] + n_in * half, colour);
      disc(run[i], half, colour);
      left = run[i] + n_out * half;
      right = run[i] - n_out * half;
    }
  }
  const Point n_last = LeftNormal(direction[segments - 1]);
  quad(left, right, run[segments] - n_last * half, run[segments] + n_last * half, colour);
}

}  // namespace twomr::render::detail
