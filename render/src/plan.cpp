// Validation and layout of a picture (no OpenGL).
//
// Order of decisions: validate -> world rectangle to show (request window or fit) -> margins
// from measured label sizes -> one scale for both axes (the shorter side of the window is
// widened) -> grid step (1-2-5, spaced so labels never touch) -> legend corner (the one crossing
// the fewest samples) -> scale bar in a free bottom corner -> texts.

#include "plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>

#include "font.hpp"
#include "occupancy.hpp"
#include "twomr/render/errors.hpp"

namespace twomr::render::detail {
namespace {

constexpr double kWheelWidthPerRadius = 0.6;  // radial thickness of a drawn wheel / r_w
constexpr double kMaxGeometry_m = 1e6;        // robot sizes beyond this are input errors
constexpr std::size_t kMaxIdCodepoints = 24;  // longer ids are shortened in the legend
// Polygons are filled by ear clipping, whose cost grows with the square of the corners (the cube
// at worst); round obstacles are discs.
constexpr std::size_t kMaxPolygonCorners = 256;
// Grid lines are >= 57 px apart, so no picture has more; the bound also guarantees loops over
// k * step end even where k + 1 == k in double precision.
constexpr double kMaxGridLines = 200;

bool IsFinite(double v) { return std::isfinite(v); }

// {1, 2, 5} x 10^k: the smallest such value >= v (v > 0, finite).
double NiceCeil(double v) {
  const double exponent = std::floor(std::log10(v));
  const double base = std::pow(10.0, exponent);
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * base >= v * (1 - 1e-9)) return m * base;
  }
  return 10 * base;
}

// {1, 2, 5} x 10^k: the largest such value <= v (v > 0, finite).
double NiceFloor(double v) {
  const double exponent = std::floor(std::log10(v));
  const double base = std::pow(10.0, exponent);
  for (double m : {10.0, 5.0, 2.0, 1.0}) {
    if (m * base <= v * (1 + 1e-9)) return m * base;
  }
  return base;
}

// {1, 2, 5} x 10^k: the nearest such value to v on a log scale (v > 0, finite).
double NiceNearest(double v) {
  const double up = NiceCeil(v), down = NiceFloor(v);
  return (up / v < v / down) ? up : down;
}

double NextNice(double step) { return NiceCeil(step * 1.5); }

int DecimalsFor(double step_m) {
  return std::clamp(static_cast<int>(-std::floor(std::log10(step_m) + 1e-9)), 0, 12);
}

// Tick label: fixed decimals, a true minus sign (U+2212), never "-0".
std::string FormatValue(double value, int decimals) {
  char buffer[64];
  if (std::fabs(value) >= 1e15) {
    std::snprintf(buffer, sizeof buffer, "%.3g", std::fabs(value));
  } else {
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, std::fabs(value));
  }
  bool all_zero = true;
  for (const char* c = buffer; *c != 0; ++c) {
    if (*c >= '1' && *c <= '9') all_zero = false;
  }
  std::string text = buffer;
  if (value < 0 && !all_zero) text = "\u2212" + text;
  return text;
}

std::string FormatLength(double length_m) {
  char buffer[64];
  if (length_m < 1e-2) {
    std::snprintf(buffer, sizeof buffer, "%g mm", length_m * 1e3);
  } else if (length_m >= 1e3) {
    std::snprintf(buffer, sizeof buffer, "%g km", length_m * 1e-3);
  } else {
    std::snprintf(buffer, sizeof buffer, "%g m", length_m);
  }
  return buffer;
}

std::string ShortId(const std::string& id) {
  const std::u32string codepoints = DecodeUtf8(id);
  if (codepoints.size() <= kMaxIdCodepoints) return id;
  // Cut at a code point boundary of the original UTF-8 and add an ellipsis.
  std::size_t kept = 0, bytes = 0;
  while (bytes < id.size() && kept < kMaxIdCodepoints - 1) {
    const auto lead = static_cast<unsigned char>(id[bytes]);
    std::size_t length = lead < 0x80             ? 1
                         : (lead & 0xE0) == 0xC0 ? 2
                         : (lead & 0xF0) == 0xE0 ? 3
                                                 : 4;
    bytes += length;
    ++kept;
  }
  return id.substr(0, std::min(bytes, id.size())) + "\u2026";
}

void ValidateSize(const RenderRequest& request, const RenderLimits& limits) {
  const auto check = [](int value, int min_px, int max_px, const char* field) {
    if (value < min_px) {
      throw InvalidRequest(field, std::string(field) + " must be at least " +
                                      std::to_string(min_px) + " px, got " + std::to_string(value));
    }
    if (value > max_px) {
      throw LimitExceeded(field, std::string(field) + " " + std::to_string(value) +
                                     " px exceeds the limit of " + std::to_string(max_px) + " px");
    }
  };
  check(request.width_px, limits.min_width_px, limits.max_width_px, "width");
  check(request.height_px, limits.min_height_px, limits.max_height_px, "height");
}

// The smallest width of a window around `centre` that double arithmetic still resolves.
double MinimumSpan(double centre) { return 1e-9 * std::max(1.0, std::fabs(centre)); }

void ValidateWindow(const std::array<double, 4>& w) {
  for (double v : w) {
    if (!IsFinite(v)) throw InvalidRequest("window", "window values must be finite");
  }
  if (!(w[2] > w[0]) || !(w[3] > w[1])) {
    throw InvalidRequest("window", "window must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1");
  }
  const double span_x = w[2] - w[0], span_y = w[3] - w[1];
  if (!IsFinite(span_x) || !IsFinite(span_y)) {
    throw InvalidRequest("window", "window is too large");
  }
  if (span_x < MinimumSpan(0.5 * (w[0] + w[2])) || span_y < MinimumSpan(0.5 * (w[1] + w[3]))) {
    throw InvalidRequest("window", "window is too small to resolve at its position");
  }
}

void ValidateTrack(const RobotTrack& track, std::size_t index) {
  const std::string prefix = "tracks[" + std::to_string(index) + "]";
  const std::size_t n = track.x_m.size();
  if (track.y_m.size() != n || track.theta_rad.size() != n) {
    throw InvalidRequest(prefix, "robot '" + track.id + "': x, y and theta have different lengths");
  }
  const auto check_series = [&](const std::vector<double>& series, const char* name) {
    for (std::size_t k = 0; k < series.size(); ++k) {
      if (!IsFinite(series[k]) || std::fabs(series[k]) > 1e300) {
        throw InvalidRequest(prefix + "." + name + "[" + std::to_string(k) + "]",
                             "robot '" + track.id + "': " + name + "[" + std::to_string(k) +
                                 "] is not a finite number in range");
      }
    }
  };
  check_series(track.x_m, "x");
  check_series(track.y_m, "y");
  check_series(track.theta_rad, "theta");
  const auto check_size = [&](double value, const char* name) {
    if (!IsFinite(value) || value < 0 || value > kMaxGeometry_m) {
      throw InvalidRequest(prefix + "." + name, "robot '" + track.id + "': " + name +
                                                    " must be finite, >= 0 and <= 1e6 m");
    }
  };
  check_size(track.wheel_distance_m, "wheel_distance_m");
  check_size(track.wheel_radius_m, "wheel_radius_m");
  check_size(track.body_radius_m, "body_radius_m");
  if (track.odometry_x_m.size() != track.odometry_y_m.size()) {
    throw InvalidRequest(prefix + ".odometry_y", "robot '" + track.id +
                                                     "': odometry x and y have different lengths");
  }
  check_series(track.odometry_x_m, "odometry_x");
  check_series(track.odometry_y_m, "odometry_y");
  for (std::size_t k = 0; k < track.waypoints.size(); ++k) {
    const Waypoint& w = track.waypoints[k];
    const bool heading_ok = !w.theta_rad || (IsFinite(*w.theta_rad) && std::fabs(*w.theta_rad) <= 1e300);
    if (!IsFinite(w.x_m) || !IsFinite(w.y_m) || std::fabs(w.x_m) > 1e300 ||
        std::fabs(w.y_m) > 1e300 || !heading_ok) {
      throw InvalidRequest(prefix + ".waypoints[" + std::to_string(k) + "]",
                           "robot '" + track.id + "': waypoint " + std::to_string(k) +
                               " is not finite numbers in range");
    }
  }
}

bool InRange(double v) { return IsFinite(v) && std::fabs(v) <= 1e300; }

// The world's elements are named in messages by index and, where given, by name.
void ValidateWorld(const World& world) {
  const auto named = [](const std::string& name) {
    return name.empty() ? std::string() : " ('" + name + "')";
  };
  if (world.arena_m) {
    const auto& a = *world.arena_m;
    for (double v : a) {
      if (!InRange(v)) throw InvalidRequest("world.arena", "arena bounds must be finite numbers in range");
    }
    if (!(a[2] > a[0]) || !(a[3] > a[1])) {
      throw InvalidRequest("world.arena", "arena must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1");
    }
  }
  for (std::size_t i = 0; i < world.walls.size(); ++i) {
    const WorldSegment& w = world.walls[i];
    for (double v : {w.from_m[0], w.from_m[1], w.to_m[0], w.to_m[1]}) {
      if (!InRange(v)) {
        throw InvalidRequest("world.walls[" + std::to_string(i) + "]",
                             "wall " + std::to_string(i) + named(w.name) + ": ends must be finite numbers in range");
      }
    }
  }
  for (std::size_t i = 0; i < world.discs.size(); ++i) {
    const WorldDisc& d = world.discs[i];
    if (!InRange(d.centre_m[0]) || !InRange(d.centre_m[1]) || !IsFinite(d.radius_m) ||
        !(d.radius_m > 0) || d.radius_m > 1e300) {
      throw InvalidRequest("world.discs[" + std::to_string(i) + "]",
                           "disc " + std::to_string(i) + named(d.name) +
                               ": centre must be finite and radius finite and > 0");
    }
  }
  for (std::size_t i = 0; i < world.polygons.size(); ++i) {
    const WorldPolygon& p = world.polygons[i];
    const std::string field = "world.polygons[" + std::to_string(i) + "]";
    if (p.corners_m.size() < 3 || p.corners_m.size() > kMaxPolygonCorners) {
      throw InvalidRequest(field, "polygon " + std::to_string(i) + named(p.name) + ": needs 3 to " +
                                      std::to_string(kMaxPolygonCorners) + " corners, got " +
                                      std::to_string(p.corners_m.size()));
    }
    for (std::size_t k = 0; k < p.corners_m.size(); ++k) {
      if (!InRange(p.corners_m[k][0]) || !InRange(p.corners_m[k][1])) {
        throw InvalidRequest(field + ".corners[" + std::to_string(k) + "]",
                             "polygon " + std::to_string(i) + named(p.name) + ": corner " +
                                 std::to_string(k) + " must be finite numbers in range");
      }
    }
  }
}

// Indices of the tracks to draw, in track order (so colours and legend order never depend on
// how the request lists them).
std::vector<std::size_t> SelectTracks(const RenderRequest& request,
                                      std::span<const RobotTrack> tracks) {
  std::unordered_map<std::string, std::size_t> by_id;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (!by_id.emplace(tracks[i].id, i).second) {
      throw InvalidRequest("tracks[" + std::to_string(i) + "].id",
                           "robot id '" + tracks[i].id + "' appears twice");
    }
  }
  std::vector<std::size_t> drawn;
  if (!request.robots) {
    for (std::size_t i = 0; i < tracks.size(); ++i) drawn.push_back(i);
    return drawn;
  }
  std::set<std::size_t> chosen;
  const auto& ids = *request.robots;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const std::string field = "robots[" + std::to_string(k) + "]";
    const auto found = by_id.find(ids[k]);
    if (found == by_id.end()) throw UnknownRobot(field, "unknown robot '" + ids[k] + "'");
    if (!chosen.insert(found->second).second) {
      throw InvalidRequest(field, "robot '" + ids[k] + "' is listed twice");
    }
  }
  drawn.assign(chosen.begin(), chosen.end());
  return drawn;
}

struct Box {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
  bool empty() const { return !(x1 >= x0); }
  void add(double x, double y, double r = 0) {
    x0 = std::min(x0, x - r);
    y0 = std::min(y0, y - r);
    x1 = std::max(x1, x + r);
    y1 = std::max(y1, y + r);
  }
};

// The world rectangle that fits every selected sample and footprint, the odometry and the
// waypoints of the selected robots and the whole world, with a margin. With a world, the odometry
// is drawn (clipped at the plot's edge) but does not widen the view: wheels spinning against a
// wall or another robot dead-reckon metres through it, which would shrink the arena the robots
// really stay in to a corner of the picture.
std::array<double, 4> FitWindow(std::span<const RobotTrack> tracks,
                                const std::vector<std::size_t>& drawn, const World& world) {
  Box box;
  double extent_max = 0;
  const bool fit_odometry = world.empty();
  for (std::size_t index : drawn) {
    const RobotTrack& t = tracks[index];
    for (std::size_t k = 0; fit_odometry && k < t.odometry_x_m.size(); ++k) box.add(t.odometry_x_m[k], t.odometry_y_m[k]);
    for (const Waypoint& w : t.waypoints) box.add(w.x_m, w.y_m);
    if (t.x_m.empty()) continue;
    for (std::size_t k = 0; k < t.x_m.size(); ++k) box.add(t.x_m[k], t.y_m[k]);
    const double extent = FootprintExtent(t);
    box.add(t.x_m.back(), t.y_m.back(), extent);
    extent_max = std::max(extent_max, extent);
  }
  if (world.arena_m) {
    box.add((*world.arena_m)[0], (*world.arena_m)[1]);
    box.add((*world.arena_m)[2], (*world.arena_m)[3]);
  }
  for (const WorldSegment& w : world.walls) {
    box.add(w.from_m[0], w.from_m[1]);
    box.add(w.to_m[0], w.to_m[1]);
  }
  for (const WorldDisc& d : world.discs) box.add(d.centre_m[0], d.centre_m[1], d.radius_m);
  for (const WorldPolygon& p : world.polygons) {
    for (const auto& c : p.corners_m) box.add(c[0], c[1]);
  }
  if (box.empty()) return {-1.0, -1.0, 1.0, 1.0};
  const double cx = 0.5 * (box.x0 + box.x1), cy = 0.5 * (box.y0 + box.y1);
  double span = std::max(box.x1 - box.x0, box.y1 - box.y0);
  if (!IsFinite(span) || span > 1e300) {
    throw InvalidRequest("tracks", "the trajectories span too large a region to draw");
  }
  // A robot that has not moved still gets a picture a few footprints wide (or 1 m without one).
  if (span <= 0) span = extent_max > 0 ? 4 * extent_max : 1.0;
  const double min_span = std::max(MinimumSpan(std::max(std::fabs(cx), std::fabs(cy))),
                                   extent_max > 0 ? 4 * extent_max : 0.0);
  const double half_x = 0.5 * std::max(box.x1 - box.x0, min_span) + 0.06 * span;
  const double half_y = 0.5 * std::max(box.y1 - box.y0, min_span) + 0.06 * span;
  return {cx - half_x, cy - half_y, cx + half_x, cy + half_y};
}

}  // namespace

double FootprintExtent(const RobotTrack& track) {
  const double wheel_outer_m =
      track.wheel_radius_m > 0
          ? std::hypot(track.wheel_distance_m + 0.5 * kWheelWidthPerRadius * track.wheel_radius_m,
                       track.wheel_radius_m)
          : track.wheel_distance_m;
  return std::max(track.body_radius_m, wheel_outer_m);
}

double WheelWidthPerRadius() { return kWheelWidthPerRadius; }

namespace {

bool Overlap(const PixelRect& a, const PixelRect& b) {
  return a.x0_px < b.x1_px && b.x0_px < a.x1_px && a.y0_px < b.y1_px && b.y0_px < a.y1_px;
}

// World to final pixels, clamped as the drawing clamps, so absurd but finite inputs stay finite.
PointPx Px(const WorldToPixel& to_pixel, double x_m, double y_m) {
  constexpr double kFar = 1e12;
  const auto p = to_pixel(x_m, y_m);
  return {std::clamp(p[0], -kFar, kFar), std::clamp(p[1], -kFar, kFar)};
}

std::vector<double> FootprintScales(std::span<const RobotTrack> tracks,
                                    const std::vector<std::size_t>& drawn, double scale, double u) {
  // Tiny robots are drawn larger (never below ~6 px radius) so the footprint stays visible.
  std::vector<double> out;
  for (std::size_t index : drawn) {
    const double extent_px = FootprintExtent(tracks[index]) * scale;
    const double min_px = 6.0 * u;
    out.push_back(extent_px > 0 && extent_px < min_px ? min_px / extent_px : 1.0);
  }
  return out;
}

// Everything the plot draws, each shape grown by `clear_px`: a box that touches none of it
// covers nothing drawn.
Occupancy DrawnArea(const PixelRect& plot, double cell_px, const WorldToPixel& to_pixel,
                    std::span<const RobotTrack> tracks, const std::vector<std::size_t>& drawn,
                    const std::vector<double>& footprint_scale, const World& world,
                    double path_width_px, double u, double clear_px) {
  Occupancy area(plot, cell_px);
  const double scale = to_pixel.scale_px_per_m;
  // A path's samples are thinned to one per cell: a skipped sample lies within a cell of the
  // last one kept, so growing the stroke by a cell still covers it.
  const double series_half_px = 0.5 * path_width_px + clear_px + cell_px;
  const auto series = [&](const std::vector<double>& xs, const std::vector<double>& ys) {
    if (xs.empty()) return;
    PointPx kept = Px(to_pixel, xs[0], ys[0]);
    area.mark_disc(kept, series_half_px);
    for (std::size_t k = 1; k < xs.size(); ++k) {
      const PointPx next = Px(to_pixel, xs[k], ys[k]);
      const double dx = next.x - kept.x, dy = next.y - kept.y;
      if (dx * dx + dy * dy < cell_px * cell_px && k + 1 < xs.size()) continue;
      area.mark_segment(kept, next, series_half_px);
      kept = next;
    }
  };
  if (world.arena_m) {
    const auto& a = *world.arena_m;
    const PointPx c[4] = {Px(to_pixel, a[0], a[1]), Px(to_pixel, a[2], a[1]),
                          Px(to_pixel, a[2], a[3]), Px(to_pixel, a[0], a[3])};
    for (int k = 0; k < 4; ++k) area.mark_segment(c[k], c[(k + 1) % 4], 0.5 * kArenaWidth * u + clear_px);
  }
  for (const WorldSegment& w : world.walls) {
    area.mark_segment(Px(to_pixel, w.from_m[0], w.from_m[1]), Px(to_pixel, w.to_m[0], w.to_m[1]),
                      0.5 * kWallWidth * u + clear_px);
  }
  for (const WorldDisc& d : world.discs) {
    area.mark_disc(Px(to_pixel, d.centre_m[0], d.centre_m[1]),
                   std::min(1e12, d.radius_m * scale) + kObstacleOutline * u + clear_px);
  }
  std::vector<PointPx> corners;
  for (const WorldPolygon& p : world.polygons) {
    corners.clear();
    for (const auto& c : p.corners_m) corners.push_back(Px(to_pixel, c[0], c[1]));
    area.mark_polygon(corners, kObstacleOutline * u + clear_px);
  }
  for (std::size_t d = 0; d < drawn.size(); ++d) {
    const RobotTrack& t = tracks[drawn[d]];
    series(t.x_m, t.y_m);
    series(t.odometry_x_m, t.odometry_y_m);
    for (const Waypoint& w : t.waypoints) {
      const double reach = w.theta_rad ? kWaypointTick : kWaypointRadius + kWaypointStroke;
      area.mark_disc(Px(to_pixel, w.x_m, w.y_m), reach * u + clear_px);
    }
    if (t.x_m.empty()) continue;
    area.mark_disc(Px(to_pixel, t.x_m.front(), t.y_m.front()), 4.5 * std::sqrt(2.0) * u + clear_px);
    const double extent_px = FootprintExtent(t) * scale * footprint_scale[d];
    area.mark_disc(Px(to_pixel, t.x_m.back(), t.y_m.back()),
                   std::max(extent_px, 3.0 * u) + 1.5 * u + clear_px);
  }
  area.finish();
  return area;
}

// The free place for a w x h box inside `plot` (keeping `inset` off the frame) nearest to one of
// its corners, corners tried in `order` when equally near (0 top-right, 1 top-left,
// 2 bottom-right, 3 bottom-left); none when the drawing leaves no such place.
std::optional<PixelRect> FreePlace(const Occupancy& area, const PixelRect& plot, double inset,
                                   double w, double h, const std::array<int, 4>& order,
                                   double step_px, const std::optional<PixelRect>& avoid) {
  const double x_lo = plot.x0_px + inset, x_hi = plot.x1_px - inset - w;
  const double y_lo = plot.y0_px + inset, y_hi = plot.y1_px - inset - h;
  if (x_hi < x_lo || y_hi < y_lo) return std::nullopt;
  std::array<std::array<double, 2>, 4> corners{};
  for (int r = 0; r < 4; ++r) {
    const int which = order[r];
    corners[r] = {(which == 0 || which == 2) ? x_hi : x_lo, which < 2 ? y_lo : y_hi};
  }
  std::vector<double> xs, ys;
  for (double x = x_lo; x < x_hi; x += step_px) xs.push_back(x);
  xs.push_back(x_hi);
  for (double y = y_lo; y < y_hi; y += step_px) ys.push_back(y);
  ys.push_back(y_hi);
  std::optional<PixelRect> best;
  double best_distance = std::numeric_limits<double>::infinity();
  int best_rank = 4;
  for (double y : ys) {
    for (double x : xs) {
      double distance = std::numeric_limits<double>::infinity();  // squared
      int rank = 4;
      for (int r = 0; r < 4; ++r) {
        const auto& c = corners[r];
        const double d = (x - c[0]) * (x - c[0]) + (y - c[1]) * (y - c[1]);
        if (d < distance) {
          distance = d;
          rank = r;
        }
      }
      if (distance > best_distance || (distance == best_distance && rank >= best_rank)) continue;
      const PixelRect box{x, y, x + w, y + h};
      if (avoid && Overlap(box, *avoid)) continue;
      if (!area.is_free(box)) continue;
      best = box;
      best_distance = distance;
      best_rank = rank;
    }
  }
  return best;
}

}  // namespace

Plan MakePlan(const RenderRequest& request, std::span<const RobotTrack> tracks,
              const World& world, const RenderOptions& options) {
  using Canvas = RenderRequest::Canvas;
  const RenderLimits& limits = options.limits;
  {
    // The side the scene chooses is not the caller's: only the given one is checked.
    RenderRequest given = request;
    if (request.canvas == Canvas::width_from_scene) given.width_px = limits.min_width_px;
    if (request.canvas == Canvas::height_from_scene) given.height_px = limits.min_height_px;
    ValidateSize(given, limits);
  }
  if (request.window_m) ValidateWindow(*request.window_m);
  ValidateWorld(world);
  Plan plan;
  Layout& layout = plan.layout;
  layout.drawn = SelectTracks(request, tracks);
  for (std::size_t index : layout.drawn) ValidateTrack(tracks[index], index);

  const std::array<double, 4> wanted =
      request.window_m ? *request.window_m : FitWindow(tracks, layout.drawn, world);
  const double span_x = wanted[2] - wanted[0], span_y = wanted[3] - wanted[1];

  int width = request.width_px, height = request.height_px;
  const auto clamp_width = [&](double w) {
    return static_cast<int>(std::clamp(std::round(w), static_cast<double>(limits.min_width_px),
                                       static_cast<double>(limits.max_width_px)));
  };
  const auto clamp_height = [&](double h) {
    return static_cast<int>(std::clamp(std::round(h), static_cast<double>(limits.min_height_px),
                                       static_cast<double>(limits.max_height_px)));
  };
  // A first guess of the chosen side (the window's aspect on the whole canvas) fixes the sizes
  // of text and lines; the margins below then make the plot itself take the window's aspect.
  if (request.canvas == Canvas::width_from_scene) width = clamp_width(height * span_x / span_y);
  if (request.canvas == Canvas::height_from_scene) height = clamp_height(width * span_y / span_x);

  const int short_side = std::min(width, height);
  plan.unit_px = std::max(0.6, short_side / 800.0);
  const double u = plan.unit_px;
  layout.path_width_px = std::clamp(2.25 * u, 1.5, 9.0);
  bool decorations = short_side >= 160;
  const int font_px = std::clamp(static_cast<int>(std::lround(short_side * 0.0175)), 10, 40);

  Font* font = decorations ? &Font::for_thread(options.font_path) : nullptr;
  const auto text_width = [&](const std::string& s) { return font->measure(s, font_px).width_px; };
  TextMetrics line{};
  if (font != nullptr) line = font->measure("0", font_px);
  const int pad = static_cast<int>(std::lround(0.6 * font_px));
  const int gap = std::max(2, static_cast<int>(std::lround(0.3 * font_px)));
  const int tick = static_cast<int>(std::round(4 * u));
  const double inset = std::round(0.6 * font_px);  // boxes inside the plot keep off the frame

  // Top and bottom margins depend on the font only (and what goes below the plot); left and
  // right on the tick labels (and what goes beside it).
  int top = 1, bottom = 1, left = 1, right = 1;
  int extra_bottom_px = 0;  // below the axis title: a legend or scale bar that found no room inside
  const auto set_vertical_margins = [&] {
    if (decorations) {
      top = pad + (request.title.empty() ? 0 : line.height_px() + gap) + line.height_px() / 2 + 1;
      bottom = pad + line.height_px() + gap + line.height_px() + gap + tick + extra_bottom_px;
    } else {
      top = bottom = 1;
    }
  };

  // Fits the wanted window into the plot with one scale, then picks the grid step. The left
  // margin depends on the y labels, whose widths depend on the step, which depends on the scale,
  // which depends on the margin: a few passes settle it. A side the scene chooses is set in each
  // pass so that the plot gets the window's aspect. False when the plot has no room.
  double scale = 1, step = 1;
  std::array<double, 4> window{};
  const auto fit = [&](int extra_right_px, int extra_bottom) -> bool {
    extra_bottom_px = decorations ? extra_bottom : 0;
    set_vertical_margins();
    std::string widest_y = "\u22120.00", widest_x = "\u22120.00";
    for (int pass = 0; pass < 4; ++pass) {
      if (decorations) {
        left = pad + line.height_px() + gap + text_width(widest_y) + gap + tick;
        right = pad + text_width(widest_x) / 2 + 1 + extra_right_px;
      } else {
        left = right = 1;
      }
      if (request.canvas == Canvas::width_from_scene) {
        width = clamp_width(left + right + (height - top - bottom) * span_x / span_y);
      } else if (request.canvas == Canvas::height_from_scene) {
        height = clamp_height(top + bottom + (width - left - right) * span_y / span_x);
      }
      const int plot_w = width - left - right, plot_h = height - top - bottom;
      if (plot_w < 8 || plot_h < 8) return false;
      scale = std::min(plot_w / span_x, plot_h / span_y);
      if (!IsFinite(scale) || scale <= 0) {
        throw InvalidRequest(request.window_m ? "window" : "tracks", "cannot scale the window");
      }
      const double cx = 0.5 * (wanted[0] + wanted[2]), cy = 0.5 * (wanted[1] + wanted[3]);
      const double half_x = 0.5 * plot_w / scale, half_y = 0.5 * plot_h / scale;
      window = {cx - half_x, cy - half_y, cx + half_x, cy + half_y};
      // Grid lines about 90 px apart (1-2-5 steps), never so close that labels touch.
      const double target_px =
          decorations ? std::max(90.0 * u, 4.0 * font_px) : std::max(8.0, short_side / 4.0);
      step = NiceNearest(target_px / scale);
      if (!decorations) return true;
      for (int guard = 0; guard < 60; ++guard) {
        const int decimals = DecimalsFor(step);
        int widest = 0;
        for (double v : {window[0], window[2]}) {
          widest = std::max(widest, text_width(FormatValue(std::round(v / step) * step, decimals)));
        }
        if (step * scale >= widest + font_px && step * scale >= 2.0 * line.height_px()) break;
        step = NextNice(step);
      }
      const int decimals = DecimalsFor(step);
      const auto widest_label = [&](double lo, double hi) {
        std::string best = FormatValue(0, decimals);
        int best_px = text_width(best);
        const double first = std::ceil(lo / step);
        for (double k = first; k * step <= hi && k < first + kMaxGridLines; k += 1) {
          std::string label = FormatValue(k * step, decimals);
          if (const int w = text_width(label); w > best_px) {
            best_px = w;
            best = std::move(label);
          }
        }
        return best;
      };
      const std::string now_y = widest_label(window[1], window[3]);
      const std::string now_x = widest_label(window[0], window[2]);
      const bool settled =
          text_width(now_y) <= text_width(widest_y) && text_width(now_x) <= text_width(widest_x);
      widest_y = now_y;
      widest_x = now_x;
      if (settled && pass > 0) return true;
    }
    return true;
  };
  if (decorations && !fit(0, 0)) decorations = false;  // labels would leave no room for a plot
  if (!decorations) {
    font = nullptr;
    if (!fit(0, 0)) throw InvalidRequest("width", "the picture is too small to lay out");
  }

  // Legend rows: one per robot, then the explanations of the markers the picture has; rows that
  // do not fit in 60% of the plot's height are summarised as "+N more".
  const int row_h = static_cast<int>(std::lround(1.35 * font_px));
  const int legend_pad = static_cast<int>(std::lround(0.5 * font_px));
  const int swatch_w = 2 * font_px;
  std::vector<LegendRow> rows;
  std::vector<std::string> row_texts;
  double legend_w = 0, legend_h = 0;
  if (decorations && !layout.drawn.empty()) {
    bool any_odometry = false, any_waypoint = false;
    for (std::size_t index : layout.drawn) {
      any_odometry = any_odometry || !tracks[index].odometry_x_m.empty();
      any_waypoint = any_waypoint || !tracks[index].waypoints.empty();
    }
    const int marker_rows = 2 + (any_odometry ? 1 : 0) + (any_waypoint ? 1 : 0);
    const int max_rows =
        std::max(0, static_cast<int>((0.6 * (height - top - bottom) - 2 * legend_pad) / row_h));
    const std::size_t robot_rows = layout.drawn.size();
    std::size_t shown = robot_rows;
    const bool more = static_cast<int>(robot_rows) + marker_rows > max_rows;
    if (more) shown = static_cast<std::size_t>(std::max(0, max_rows - marker_rows - 1));
    for (std::size_t k = 0; k < shown; ++k) {
      rows.push_back({LegendRow::Kind::robot, layout.drawn[k], 0, 0, 0});
      row_texts.push_back(ShortId(tracks[layout.drawn[k]].id));
    }
    if (more) {
      rows.push_back({LegendRow::Kind::more, 0, 0, 0, 0});
      // Appended piecewise: g++ 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
      std::string summary = "+";
      summary += std::to_string(robot_rows - shown);
      summary += " more";
      row_texts.push_back(std::move(summary));
    }
    rows.push_back({LegendRow::Kind::start_marker, 0, 0, 0, 0});
    row_texts.push_back("start");
    rows.push_back({LegendRow::Kind::footprint_marker, 0, 0, 0, 0});
    row_texts.push_back("last pose");
    if (any_odometry) {
      rows.push_back({LegendRow::Kind::odometry, 0, 0, 0, 0});
      row_texts.push_back("odometry");
    }
    if (any_waypoint) {
      rows.push_back({LegendRow::Kind::waypoint, 0, 0, 0, 0});
      row_texts.push_back("waypoint");
    }
    if (static_cast<int>(rows.size()) > std::max(max_rows, 0) || shown == 0) rows.clear();
    int widest_text = 0;
    for (const std::string& text : row_texts) widest_text = std::max(widest_text, text_width(text));
    legend_w = legend_pad + swatch_w + gap + widest_text + legend_pad;
    legend_h = 2.0 * legend_pad + static_cast<double>(rows.size()) * row_h;
  }

  const auto plot_rect = [&] {
    return PixelRect{static_cast<double>(left), static_cast<double>(top),
                     static_cast<double>(width - right), static_cast<double>(height - bottom)};
  };
  const auto mapping = [&] {
    return WorldToPixel{window[0], window[3], scale, static_cast<double>(left),
                        static_cast<double>(top)};
  };

  // The legend and the scale bar go where the plot draws nothing: the free place nearest a
  // corner (legend: top-right first; scale bar: bottom-left first). Without one, the legend goes
  // beside the plot on the right if the plot keeps 65% of its width, else below it, and the
  // scale bar below it. Moving something out rescales the plot, so the places are looked for
  // again; each move is made once, so this ends.
  enum class Place { none, inside, right, below };
  Place legend_place = rows.empty() ? Place::none : Place::inside;
  bool bar_below = false, bar_wanted = decorations;
  std::optional<PixelRect> legend_box, bar_box;
  double bar_m = 0, bar_box_w = 0, bar_box_h = 0;
  const double cell_px = std::max(3.0, short_side / 270.0);
  // Places for the legend and scale bar are tried this far apart (a few px at 800 px).
  const double place_step_px = std::max(cell_px, short_side / 200.0);
  const double clear_px = 1.0 + 2.0 * u;
  const auto extra_right = [&] {
    return legend_place == Place::right ? static_cast<int>(std::ceil(legend_w + inset)) : 0;
  };
  const auto extra_bottom = [&] {
    return (legend_place == Place::below ? static_cast<int>(std::ceil(legend_h + inset)) : 0) +
           (bar_below ? static_cast<int>(std::ceil(bar_box_h + inset)) : 0);
  };
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (!fit(extra_right(), extra_bottom())) {
      // No room for the plot with them outside: leave them out rather than cover anything.
      if (legend_place == Place::right || legend_place == Place::below) legend_place = Place::none;
      if (bar_below) bar_wanted = bar_below = false;
      fit(0, 0);
    }
    const PixelRect plot = plot_rect();
    const double plot_w = plot.x1_px - plot.x0_px, plot_h = plot.y1_px - plot.y0_px;
    legend_box.reset();
    bar_box.reset();
    if (legend_place == Place::none && !bar_wanted) break;
    const std::vector<double> scales = FootprintScales(tracks, layout.drawn, scale, u);
    const Occupancy area = DrawnArea(plot, cell_px, mapping(), tracks, layout.drawn, scales, world,
                                     layout.path_width_px, u, clear_px);
    bool again = false;
    if (legend_place == Place::inside) {
      if (legend_w <= 0.45 * plot_w) {
        legend_box = FreePlace(area, plot, inset, legend_w, legend_h, {0, 1, 2, 3}, place_step_px, std::nullopt);
      }
      if (!legend_box) {
        const int beside = static_cast<int>(std::ceil(legend_w + inset));
        const int below = static_cast<int>(std::ceil(legend_h + inset));
        const bool right_fits = fit(beside, extra_bottom());
        const double right_keeps = right_fits ? (width - left - right) / plot_w : 0.0;
        const bool below_fits = legend_w <= plot_w && fit(0, extra_bottom() + below);
        const double below_keeps = below_fits ? (height - top - bottom) / plot_h : 0.0;
        if (right_fits && right_keeps >= 0.65) {
          legend_place = Place::right;
        } else if (below_fits && below_keeps >= 0.65) {
          legend_place = Place::below;
        } else if (right_fits || below_fits) {
          legend_place = right_keeps >= below_keeps ? Place::right : Place::below;
        } else {
          legend_place = Place::none;
        }
        again = true;
      }
    } else if (legend_place == Place::right) {
      legend_box = PixelRect{plot.x1_px + inset, plot.y0_px, plot.x1_px + inset + legend_w,
                             plot.y0_px + legend_h};
    } else if (legend_place == Place::below) {
      const double y0 = height - extra_bottom();
      legend_box = PixelRect{plot.x0_px, y0, plot.x0_px + legend_w, y0 + legend_h};
    }
    if (!again && bar_wanted) {
      // About a fifth of the plot's width.
      bar_m = NiceFloor(0.2 * (window[2] - window[0]));
      const double bar_px = bar_m * scale;
      bar_box_w = std::max(bar_px, static_cast<double>(text_width(FormatLength(bar_m)))) + 2 * legend_pad;
      bar_box_h = legend_pad + line.height_px() + gap + 6 * u + legend_pad;
      if (!IsFinite(bar_px) || bar_box_w > 0.45 * plot_w || bar_box_h > 0.25 * plot_h) {
        // No scale bar; if it was below the plot, the plot gets that room back.
        again = bar_below;
        bar_wanted = bar_below = false;
      } else if (bar_below) {
        const double y0 = height - (bar_box_h + inset);
        bar_box = PixelRect{plot.x1_px - bar_box_w, y0, plot.x1_px, y0 + bar_box_h};
      } else {
        const std::optional<PixelRect> avoid =
            legend_place == Place::inside ? legend_box : std::optional<PixelRect>{};
        bar_box = FreePlace(area, plot, inset, bar_box_w, bar_box_h, {3, 2, 1, 0}, place_step_px, avoid);
        if (!bar_box) {
          bar_below = true;
          again = true;
        }
      }
    }
    if (!again) break;
  }
  // The last fit must be the one the places were found for.
  if (!fit(extra_right(), extra_bottom())) fit(0, 0);

  layout.width_px = width;
  layout.height_px = height;
  layout.decorations = decorations;
  layout.font_px = decorations ? font_px : 0;
  plan.tick_length_px = decorations ? tick : 0;
  layout.plot = plot_rect();
  layout.window_m = window;
  layout.to_pixel = mapping();
  layout.grid_step_m = step;

  // Grid lines, snapped to whole pixels so a 1-px line is crisp.
  const int decimals = DecimalsFor(step);
  const double first_x = std::ceil(window[0] / step), first_y = std::ceil(window[1] / step);
  for (double k = first_x; k * step <= window[2] && k < first_x + kMaxGridLines; k += 1) {
    const int column = static_cast<int>(std::floor(layout.to_pixel(k * step, 0)[0]));
    if (column >= left && column < width - right) plan.grid_x.push_back({k * step, column});
  }
  for (double k = first_y; k * step <= window[3] && k < first_y + kMaxGridLines; k += 1) {
    const int row = static_cast<int>(std::floor(layout.to_pixel(0, k * step)[1]));
    if (row >= top && row < height - bottom) plan.grid_y.push_back({k * step, row});
  }

  plan.footprint_scale = FootprintScales(tracks, layout.drawn, scale, u);

  if (!decorations) return plan;

  // Tick labels and axis titles.
  for (const GridLine& g : plan.grid_x) {
    const std::string label = FormatValue(g.value_m, decimals);
    plan.texts.push_back({label, g.pixel - text_width(label) / 2, height - bottom + tick + gap,
                          font_px, style::text, false});
  }
  for (const GridLine& g : plan.grid_y) {
    const std::string label = FormatValue(g.value_m, decimals);
    plan.texts.push_back({label, left - tick - gap - text_width(label),
                          g.pixel - line.height_px() / 2, font_px, style::text, false});
  }
  const int plot_cx = (left + width - right) / 2, plot_cy = (top + height - bottom) / 2;
  plan.texts.push_back({"x (m)", plot_cx - text_width("x (m)") / 2,
                        height - extra_bottom_px - pad - line.height_px(), font_px, style::text,
                        false});
  plan.texts.push_back(
      {"y (m)", pad, plot_cy - text_width("y (m)") / 2, font_px, style::text, true});
  if (!request.title.empty()) {
    plan.texts.push_back(
        {request.title, plot_cx - text_width(request.title) / 2, pad, font_px, style::text, false});
  }

  // The legend's markers take the one robot's colour, or a neutral grey for several, and the
  // footprint marker the proportions of the first robot that has a footprint.
  plan.marker_colour =
      layout.drawn.size() == 1 ? robot_colour(layout.drawn[0]) : style::legend_marker;
  for (std::size_t index : layout.drawn) {
    if (FootprintExtent(tracks[index]) > 0) {
      plan.legend_footprint.wheel_distance_m = tracks[index].wheel_distance_m;
      plan.legend_footprint.wheel_radius_m = tracks[index].wheel_radius_m;
      plan.legend_footprint.body_radius_m = tracks[index].body_radius_m;
      break;
    }
  }
  plan.legend_footprint.x_m = {0.0};
  plan.legend_footprint.y_m = {0.0};
  plan.legend_footprint.theta_rad = {0.0};
  plan.legend_footprint_px_per_m = 0.42 * row_h / FootprintExtent(plan.legend_footprint);

  if (legend_box) {
    layout.legend = *legend_box;
    layout.legend_outside = legend_place != Place::inside;
    for (std::size_t k = 0; k < rows.size(); ++k) {
      LegendRow row = rows[k];
      row.swatch_x0_px = layout.legend.x0_px + legend_pad;
      row.swatch_x1_px = row.swatch_x0_px + swatch_w;
      row.centre_y_px = layout.legend.y0_px + legend_pad + (static_cast<double>(k) + 0.5) * row_h;
      plan.legend_rows.push_back(row);
      plan.texts.push_back({row_texts[k], static_cast<int>(std::lround(row.swatch_x1_px)) + gap,
                            static_cast<int>(std::lround(row.centre_y_px)) - line.height_px() / 2,
                            font_px, style::text, false});
    }
  }

  if (bar_box) {
    const PixelRect box = *bar_box;
    const double bar_px = bar_m * scale;
    const std::string bar_label = FormatLength(bar_m);
    layout.scale_bar = box;
    layout.scale_bar_m = bar_m;
    const double bar_cx = 0.5 * (box.x0_px + box.x1_px);
    plan.scale_bar_x0_px = std::round(bar_cx - 0.5 * bar_px);
    plan.scale_bar_x1_px = plan.scale_bar_x0_px + bar_px;
    plan.scale_bar_y_px = box.y1_px - legend_pad - 3 * u;
    plan.texts.push_back(
        {bar_label, static_cast<int>(std::lround(bar_cx)) - text_width(bar_label) / 2,
         static_cast<int>(std::lround(box.y0_px)) + legend_pad, font_px, style::text, false});
  }
  return plan;
}

}  // namespace twomr::render::detail
