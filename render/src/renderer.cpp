// The renderer: plan (CPU) -> triangles (CPU) -> OpenGL rasterisation of each tile at
// `supersample` x the final resolution -> box filter down to RGB -> FreeType text -> PNG.
//
// Why supersampling rather than GL_LINE_SMOOTH: the result is plain coverage averaging, the same
// on every rasteriser and free of the seams smooth lines leave where strips join; llvmpipe fills
// a 1600 x 1600 buffer in a few milliseconds, which keeps an 800 x 800 picture well under budget.

#include "twomr/render/renderer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <new>
#include <numbers>

#include "font.hpp"
#include "gl_functions.hpp"
#include "mesh.hpp"
#include "plan.hpp"
#include "twomr/render/errors.hpp"

namespace twomr::render {
namespace {

using detail::Mesh;
using detail::Opaque;
using detail::Plan;
using detail::Point;
using detail::Rgba;
using detail::WithAlpha;

// Okabe & Ito (2008) without yellow-on-white first, then Paul Tol's "muted" scheme: colour-blind
// safe within each set; past 8 robots no palette keeps every pair distinguishable for everyone.
constexpr Rgb kPalette[] = {
    {0x00, 0x72, 0xB2}, {0xD5, 0x5E, 0x00}, {0x00, 0x9E, 0x73}, {0xCC, 0x79, 0xA7},
    {0xE6, 0x9F, 0x00}, {0x56, 0xB4, 0xE9}, {0x00, 0x00, 0x00}, {0xF0, 0xE4, 0x42},
    {0x33, 0x22, 0x88}, {0x88, 0xCC, 0xEE}, {0x44, 0xAA, 0x99}, {0x11, 0x77, 0x33},
    {0x99, 0x99, 0x33}, {0xDD, 0xCC, 0x77}, {0xCC, 0x66, 0x77}, {0x88, 0x22, 0x55},
    {0xAA, 0x44, 0x99},
};

// Wheel i of docs/model.md "Geometry" sits at body angle alpha_i.
constexpr double kWheelAngles_rad[3] = {std::numbers::pi / 2, 7 * std::numbers::pi / 6,
                                        11 * std::numbers::pi / 6};

using Clock = std::chrono::steady_clock;
double MillisecondsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The calling thread's context, created on first use (each render binds it at its tile size).
OffscreenContext& ContextForThread(OffscreenBackend backend) {
  struct Cache {
    std::unique_ptr<OffscreenContext> context;
    OffscreenBackend backend = OffscreenBackend::automatic;
  };
  thread_local Cache cache;
  if (cache.context == nullptr || cache.backend != backend) {
    cache.context.reset();
    cache.context = make_offscreen_context(1, 1, backend);
    cache.backend = backend;
  }
  return *cache.context;
}

struct Layers {
  Mesh plot;    // clipped to the plot rectangle
  Mesh chrome;  // frame and ticks, outside the plot
};

// World -> supersampled pixels, clamped so that absurd but finite inputs stay finite floats
// after clipping.
Point ToSupersampled(const WorldToPixel& to_pixel, double x_m, double y_m, double k) {
  const auto p = to_pixel(x_m, y_m);
  constexpr double kFar = 1e12;
  return {std::clamp(p[0] * k, -kFar, kFar), std::clamp(p[1] * k, -kFar, kFar)};
}

void AddFootprint(Mesh& mesh, const RobotTrack& track, Point centre, double px_per_m, double u_px,
                  Rgb colour) {
  const double theta = track.theta_rad.back();
  const double body_px = track.body_radius_m * px_per_m;
  const double wheel_px = track.wheel_radius_m * px_per_m;
  const double distance_px = track.wheel_distance_m * px_per_m;
  const double outline_px = 1.5 * u_px;
  // Image y points down, so a world angle a is the image direction (cos a, -sin a).
  const auto direction = [](double angle) { return Point{std::cos(angle), -std::sin(angle)}; };
  if (body_px > 0) mesh.disc(centre, body_px, WithAlpha(colour, 48));
  if (wheel_px > 0) {
    for (double alpha : kWheelAngles_rad) {
      const Point radial = direction(theta + alpha);
      const Point wheel_centre{centre.x + distance_px * radial.x,
                               centre.y + distance_px * radial.y};
      // Axle radial, so the wheel's long side (2 r_w) lies along the drive direction.
      const Point drive = direction(theta + alpha + std::numbers::pi / 2);
      mesh.oriented_rect(wheel_centre, drive, wheel_px,
                         0.5 * detail::WheelWidthPerRadius() * wheel_px, Opaque(style::wheel));
    }
  }
  const double reach_px = body_px > 0 ? body_px : std::max(distance_px, 3 * u_px);
  if (body_px > 0) mesh.ring(centre, body_px, outline_px, Opaque(colour));
  const Point heading = direction(theta);
  mesh.segment(centre, {centre.x + reach_px * heading.x, centre.y + reach_px * heading.y},
               outline_px, Opaque(colour));
  mesh.disc(centre, std::max(1.5 * u_px, outline_px), Opaque(colour));
}

void AddStartMarker(Mesh& mesh, Point at, double u_px, Rgb colour) {
  const double outer = 4.5 * u_px, inner = 3.25 * u_px;
  mesh.rect(at.x - outer, at.y - outer, at.x + outer, at.y + outer, Opaque(style::frame));
  mesh.rect(at.x - inner, at.y - inner, at.x + inner, at.y + inner, Opaque(colour));
}

void AddBox(Mesh& mesh, const PixelRect& r, double k, std::uint8_t fill_alpha) {
  const double x0 = std::round(r.x0_px) * k, y0 = std::round(r.y0_px) * k;
  const double x1 = std::round(r.x1_px) * k, y1 = std::round(r.y1_px) * k;
  mesh.rect(x0, y0, x1, y1, WithAlpha(style::background, fill_alpha));
  const Rgba edge = Opaque(style::grid);
  mesh.rect(x0, y0, x1, y0 + k, edge);
  mesh.rect(x0, y1 - k, x1, y1, edge);
  mesh.rect(x0, y0 + k, x0 + k, y1 - k, edge);
  mesh.rect(x1 - k, y0 + k, x1, y1 - k, edge);
}

void AddWaypoint(Mesh& mesh, const Waypoint& w, Point at, double u_px, Rgb colour) {
  mesh.ring(at, detail::kWaypointRadius * u_px, detail::kWaypointStroke * u_px, Opaque(colour));
  if (w.theta_rad) {
    const Point d{std::cos(*w.theta_rad), -std::sin(*w.theta_rad)};
    const double from = detail::kWaypointRadius * u_px, to = detail::kWaypointTick * u_px;
    mesh.segment({at.x + from * d.x, at.y + from * d.y}, {at.x + to * d.x, at.y + to * d.y},
                 detail::kWaypointStroke * u_px, Opaque(colour));
  }
}

// The world, under everything else: obstacles filled and outlined, walls and the arena's bounds
// as dark strokes.
void AddWorld(Mesh& mesh, const World& world, const WorldToPixel& to_pixel, double k, double u,
              const std::array<double, 4>& clip) {
  const Rgba ink = Opaque(style::wall), fill = Opaque(style::obstacle);
  std::vector<Point> points;
  for (const WorldPolygon& p : world.polygons) {
    points.clear();
    for (const auto& c : p.corners_m) points.push_back(ToSupersampled(to_pixel, c[0], c[1], k));
    mesh.polygon(points, fill, clip);
    points.push_back(points[0]);
    points.push_back(points[1]);
    mesh.polyline(points, detail::kObstacleOutline * u, ink, clip);
  }
  for (const WorldDisc& d : world.discs) {
    const Point centre = ToSupersampled(to_pixel, d.centre_m[0], d.centre_m[1], k);
    const double radius = d.radius_m * to_pixel.scale_px_per_m * k;
    // Past the clip rectangle's size a disc is drawn as a clipped polygon, so no vertex
    // strays to coordinates a float cannot hold.
    const double clip_size = std::max(clip[2] - clip[0], clip[3] - clip[1]);
    const bool off = centre.x + radius < clip[0] || centre.x - radius > clip[2] ||
                     centre.y + radius < clip[1] || centre.y - radius > clip[3];
    if (off) continue;
    if (radius <= clip_size && std::fabs(centre.x) < 1e7 && std::fabs(centre.y) < 1e7) {
      mesh.disc(centre, radius, fill);
      mesh.ring(centre, radius, detail::kObstacleOutline * u, ink);
    } else {
      points.clear();
      const int n = detail::CircleSegments(std::min(radius, 4 * clip_size));
      for (int j = 0; j < n; ++j) {
        const double a = 2 * std::numbers::pi * j / n;
        points.push_back({centre.x + radius * std::cos(a), centre.y + radius * std::sin(a)});
      }
      mesh.polygon(points, fill, clip);
      points.push_back(points[0]);
      points.push_back(points[1]);
      mesh.polyline(points, detail::kObstacleOutline * u, ink, clip);
    }
  }
  if (world.arena_m) {
    const auto& a = *world.arena_m;
    const Point c0 = ToSupersampled(to_pixel, a[0], a[1], k), c1 = ToSupersampled(to_pixel, a[2], a[1], k);
    const Point c2 = ToSupersampled(to_pixel, a[2], a[3], k), c3 = ToSupersampled(to_pixel, a[0], a[3], k);
    const Point outline[6] = {c0, c1, c2, c3, c0, c1};
    mesh.polyline(outline, detail::kArenaWidth * u, ink, clip);
  }
  for (const WorldSegment& w : world.walls) {
    const Point ends[2] = {ToSupersampled(to_pixel, w.from_m[0], w.from_m[1], k),
                           ToSupersampled(to_pixel, w.to_m[0], w.to_m[1], k)};
    mesh.polyline(ends, detail::kWallWidth * u, ink, clip);
  }
}

void BuildLayers(const Plan& plan, std::span<const RobotTrack> tracks, const World& world,
                 int k_int, Layers& layers) {
  const double k = k_int;
  const Layout& layout = plan.layout;
  const PixelRect& plot = layout.plot;
  const double u = plan.unit_px * k;  // supersampled pixels per line-width unit
  layers.plot.clear();
  layers.chrome.clear();
  Mesh& mesh = layers.plot;

  for (const auto& g : plan.grid_x) {
    mesh.rect(g.pixel * k, plot.y0_px * k, (g.pixel + 1) * k, plot.y1_px * k, Opaque(style::grid));
  }
  for (const auto& g : plan.grid_y) {
    mesh.rect(plot.x0_px * k, g.pixel * k, plot.x1_px * k, (g.pixel + 1) * k, Opaque(style::grid));
  }

  const double path_width = layout.path_width_px * k;
  const double margin = path_width + 16 * u;
  const std::array<double, 4> clip = {plot.x0_px * k - margin, plot.y0_px * k - margin,
                                      plot.x1_px * k + margin, plot.y1_px * k + margin};
  const auto inside_clip = [&](Point p, double reach) {
    return p.x + reach >= clip[0] && p.x - reach <= clip[2] && p.y + reach >= clip[1] &&
           p.y - reach <= clip[3];
  };
  AddWorld(mesh, world, layout.to_pixel, k, u, clip);
  std::vector<Point> points;
  // Odometry first, so where it agrees with the true path the solid line shows.
  for (std::size_t index : layout.drawn) {
    const RobotTrack& t = tracks[index];
    points.clear();
    for (std::size_t s = 0; s < t.odometry_x_m.size(); ++s) {
      points.push_back(ToSupersampled(layout.to_pixel, t.odometry_x_m[s], t.odometry_y_m[s], k));
    }
    mesh.dashed_polyline(points, path_width, Opaque(robot_colour(index)), clip,
                         detail::kDashOn * u, detail::kDashOff * u);
  }
  for (std::size_t index : layout.drawn) {
    const RobotTrack& t = tracks[index];
    points.clear();
    for (std::size_t s = 0; s < t.x_m.size(); ++s) {
      points.push_back(ToSupersampled(layout.to_pixel, t.x_m[s], t.y_m[s], k));
    }
    mesh.polyline(points, path_width, Opaque(robot_colour(index)), clip);
  }
  for (std::size_t index : layout.drawn) {
    const RobotTrack& t = tracks[index];
    for (const Waypoint& w : t.waypoints) {
      const Point at = ToSupersampled(layout.to_pixel, w.x_m, w.y_m, k);
      if (inside_clip(at, detail::kWaypointTick * u)) AddWaypoint(mesh, w, at, u, robot_colour(index));
    }
  }
  for (std::size_t index : layout.drawn) {
    const RobotTrack& t = tracks[index];
    if (t.x_m.empty()) continue;
    const Point start = ToSupersampled(layout.to_pixel, t.x_m.front(), t.y_m.front(), k);
    if (inside_clip(start, 0)) AddStartMarker(mesh, start, u, robot_colour(index));
  }
  for (std::size_t d = 0; d < layout.drawn.size(); ++d) {
    const std::size_t index = layout.drawn[d];
    const RobotTrack& t = tracks[index];
    if (t.x_m.empty()) continue;
    const double px_per_m = layout.to_pixel.scale_px_per_m * k * plan.footprint_scale[d];
    const Point centre = ToSupersampled(layout.to_pixel, t.x_m.back(), t.y_m.back(), k);
    if (!inside_clip(centre, detail::FootprintExtent(t) * px_per_m)) continue;
    AddFootprint(mesh, t, centre, px_per_m, u, robot_colour(index));
  }

  // A legend or scale bar outside the plot must escape the plot's scissor box.
  const auto layer_for = [&](const PixelRect& box) -> Mesh& {
    return box.x0_px >= plot.x1_px || box.y0_px >= plot.y1_px ? layers.chrome : mesh;
  };
  if (!plan.legend_rows.empty()) {
    Mesh& target = layer_for(layout.legend);
    AddBox(target, layout.legend, k, 235);
    const std::array<double, 4> no_clip = {-1e12, -1e12, 1e12, 1e12};
    for (const auto& row : plan.legend_rows) {
      const Point a{row.swatch_x0_px * k, row.centre_y_px * k};
      const Point b{row.swatch_x1_px * k, row.centre_y_px * k};
      const Point mid{0.5 * (a.x + b.x), a.y};
      // Each marker is drawn by the function that draws it in the plot.
      switch (row.kind) {
        case detail::LegendRow::Kind::robot:
          target.segment(a, b, path_width, Opaque(robot_colour(row.track)));
          break;
        case detail::LegendRow::Kind::start_marker:
          AddStartMarker(target, mid, u, plan.marker_colour);
          break;
        case detail::LegendRow::Kind::footprint_marker:
          AddFootprint(target, plan.legend_footprint, mid, plan.legend_footprint_px_per_m * k, u,
                       plan.marker_colour);
          break;
        case detail::LegendRow::Kind::odometry: {
          const Point ends[2] = {a, b};
          target.dashed_polyline(ends, path_width, Opaque(plan.marker_colour), no_clip,
                                 detail::kDashOn * u, detail::kDashOff * u);
          break;
        }
        case detail::LegendRow::Kind::waypoint:
          AddWaypoint(target, Waypoint{}, mid, u, plan.marker_colour);
          break;
        case detail::LegendRow::Kind::more:
          break;
      }
    }
  }
  if (layout.scale_bar_m > 0) {
    Mesh& target = layer_for(layout.scale_bar);
    AddBox(target, layout.scale_bar, k, 220);
    const double x0 = plan.scale_bar_x0_px * k, x1 = plan.scale_bar_x1_px * k;
    const double y = plan.scale_bar_y_px * k;
    const double half = 1.5 * u, tick = 4 * u;
    const Rgba ink = Opaque(style::text);
    target.rect(x0, y - half, x1, y + half, ink);
    target.rect(x0, y - tick, x0 + 2 * half, y + half, ink);
    target.rect(x1 - 2 * half, y - tick, x1, y + half, ink);
  }

  // Frame on the pixels just outside the plot, ticks outside the frame.
  Mesh& chrome = layers.chrome;
  const Rgba frame = Opaque(style::frame);
  const double x0 = plot.x0_px * k, y0 = plot.y0_px * k, x1 = plot.x1_px * k, y1 = plot.y1_px * k;
  chrome.rect(x0 - k, y0 - k, x1 + k, y0, frame);
  chrome.rect(x0 - k, y1, x1 + k, y1 + k, frame);
  chrome.rect(x0 - k, y0, x0, y1, frame);
  chrome.rect(x1, y0, x1 + k, y1, frame);
  const double tick = plan.tick_length_px * k;
  if (tick > 0) {
    for (const auto& g : plan.grid_x)
      chrome.rect(g.pixel * k, y1 + k, (g.pixel + 1) * k, y1 + k + tick, frame);
    for (const auto& g : plan.grid_y)
      chrome.rect(x0 - k - tick, g.pixel * k, x0 - k, (g.pixel + 1) * k, frame);
  }
}

void DrawMesh(const detail::GlFunctions& gl, const Mesh& mesh) {
  const auto& v = mesh.vertices();
  if (v.empty()) return;
  gl.glVertexPointer(2, GL_FLOAT, sizeof(detail::Vertex), &v[0].x);
  gl.glColorPointer(4, GL_UNSIGNED_BYTE, sizeof(detail::Vertex), &v[0].r);
  gl.glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(v.size()));
}

// Draws one tile whose top-left is (tile_x0, tile_y0) in supersampled image pixels.
void DrawTile(const detail::GlFunctions& gl, const Layers& layers, const PixelRect& plot, int k,
              int tile_x0, int tile_y0, int tile_w, int tile_h) {
  gl.glViewport(0, 0, tile_w, tile_h);
  gl.glMatrixMode(GL_PROJECTION);
  gl.glLoadIdentity();
  // Image y grows downwards: the tile's top row maps to the top of the viewport.
  gl.glOrtho(tile_x0, tile_x0 + tile_w, tile_y0 + tile_h, tile_y0, -1, 1);
  gl.glMatrixMode(GL_MODELVIEW);
  gl.glLoadIdentity();
  gl.glDisable(GL_DEPTH_TEST);
  gl.glDisable(GL_CULL_FACE);
  gl.glDisable(GL_LIGHTING);
  gl.glDisable(GL_TEXTURE_2D);
  gl.glDisable(GL_DITHER);
  gl.glShadeModel(GL_FLAT);
  gl.glEnable(GL_BLEND);
  gl.glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  gl.glClearColor(style::background.r / 255.0f, style::background.g / 255.0f,
                  style::background.b / 255.0f, 1.0f);
  gl.glDisable(GL_SCISSOR_TEST);
  gl.glClear(GL_COLOR_BUFFER_BIT);
  gl.glEnableClientState(GL_VERTEX_ARRAY);
  gl.glEnableClientState(GL_COLOR_ARRAY);

  const int px0 = static_cast<int>(plot.x0_px) * k, py0 = static_cast<int>(plot.y0_px) * k;
  const int px1 = static_cast<int>(plot.x1_px) * k, py1 = static_cast<int>(plot.y1_px) * k;
  gl.glEnable(GL_SCISSOR_TEST);
  // Scissor boxes are in window coordinates, whose y runs up from the viewport's bottom row.
  gl.glScissor(px0 - tile_x0, (tile_y0 + tile_h) - py1, std::max(0, px1 - px0),
               std::max(0, py1 - py0));
  DrawMesh(gl, layers.plot);
  gl.glDisable(GL_SCISSOR_TEST);
  DrawMesh(gl, layers.chrome);

  gl.glDisableClientState(GL_COLOR_ARRAY);
  gl.glDisableClientState(GL_VERTEX_ARRAY);
}

// Box-filters a tile (bottom-up RGBA, K x K samples per output pixel) into the RGB image.
// K is a template parameter so the average is a multiply-shift, not a division per channel.
template <int K>
void DownsampleK(const RgbaView& view, int tile_x0, int tile_y0, Image& image) {
  constexpr unsigned kSamples = K * K, kHalf = kSamples / 2;
  const int out_x0 = tile_x0 / K, out_y0 = tile_y0 / K;
  const int out_x1 = std::min(image.width_px, (tile_x0 + view.width_px) / K);
  const int out_y1 = std::min(image.height_px, (tile_y0 + view.height_px) / K);
  for (int y = out_y0; y < out_y1; ++y) {
    std::uint8_t* out =
        image.pixels.data() + (static_cast<std::size_t>(y) * image.width_px + out_x0) * 3;
    const std::uint8_t* rows[K];
    for (int dy = 0; dy < K; ++dy) {
      const int tile_row = y * K + dy - tile_y0;
      rows[dy] = view.data +
                 static_cast<std::size_t>(view.height_px - 1 - tile_row) * view.row_stride_bytes +
                 static_cast<std::size_t>(out_x0 * K - tile_x0) * 4;
    }
    for (int x = out_x0; x < out_x1; ++x) {
      unsigned r = kHalf, g = kHalf, b = kHalf;
      for (int dy = 0; dy < K; ++dy) {
        const std::uint8_t* in = rows[dy];
        for (int dx = 0; dx < K; ++dx) {
          r += in[4 * dx];
          g += in[4 * dx + 1];
          b += in[4 * dx + 2];
        }
        rows[dy] += 4 * K;
      }
      out[0] = static_cast<std::uint8_t>(r / kSamples);
      out[1] = static_cast<std::uint8_t>(g / kSamples);
      out[2] = static_cast<std::uint8_t>(b / kSamples);
      out += 3;
    }
  }
}

void Downsample(const RgbaView& view, int k, int tile_x0, int tile_y0, Image& image) {
  switch (k) {
    case 1:
      return DownsampleK<1>(view, tile_x0, tile_y0, image);
    case 2:
      return DownsampleK<2>(view, tile_x0, tile_y0, image);
    case 3:
      return DownsampleK<3>(view, tile_x0, tile_y0, image);
    default:
      return DownsampleK<4>(view, tile_x0, tile_y0, image);
  }
}

void DrawTexts(const Plan& plan, const std::string& font_path, Image& image) {
  if (plan.texts.empty()) return;
  detail::Font& font = detail::Font::for_thread(font_path);
  for (const detail::TextItem& item : plan.texts) {
    const detail::TextMask mask = font.rasterize(item.text, item.size_px);
    if (item.rotate_ccw) {
      detail::BlendMask(image, mask, item.x_px, item.y_px - mask.origin_x_px, item.colour, true);
    } else {
      detail::BlendMask(image, mask, item.x_px - mask.origin_x_px, item.y_px, item.colour, false);
    }
  }
}

std::string ResolvedFont(const RenderOptions& options) {
  return options.font_path.empty() ? default_font_path() : options.font_path;
}

}  // namespace

}  // namespace twomr::render

#if defined(TWOMR_RENDER_LSAN_SUPPRESSIONS)
// OSMesa (Mesa 22) keeps an osmesa_buffer (about 230 bytes) per context in a global list that it
// never frees. It is bounded by the number of contexts (one per rendering thread), so it is
// suppressed in sanitizer builds instead of failing every executable that renders. Weak, so an
// executable with its own suppression list keeps it.
extern "C" __attribute__((weak)) const char* __lsan_default_suppressions() {
  return "leak:libOSMesa.so\n";
}
#endif

namespace twomr::render {

Rgb robot_colour(std::size_t track_index) {
  return kPalette[track_index % (sizeof kPalette / sizeof kPalette[0])];
}

std::size_t palette_size() { return sizeof kPalette / sizeof kPalette[0]; }

std::string default_font_path() { return TWOMR_RENDER_DEFAULT_FONT; }

Renderer::Renderer(RenderOptions options) : options_(std::move(options)) {
  if (options_.font_path.empty()) options_.font_path = default_font_path();
  if (options_.supersample < 1 || options_.supersample > 4) {
    throw InvalidRequest("supersample", "supersample must be 1..4");
  }
  if (options_.max_tile_px < 64) throw InvalidRequest("max_tile_px", "max_tile_px must be >= 64");
  if (options_.png.compression_level < 0 || options_.png.compression_level > 9) {
    throw InvalidRequest("compression_level", "zlib compression level must be 0..9");
  }
}

namespace {
const World kNoWorld;
}  // namespace

Layout Renderer::layout(const RenderRequest& request, std::span<const RobotTrack> tracks) const {
  return detail::MakePlan(request, tracks, kNoWorld, options_).layout;
}

Layout Renderer::layout(const RenderRequest& request, const Scene& scene) const {
  return detail::MakePlan(request, scene.tracks, scene.world, options_).layout;
}

Image Renderer::render_image(const RenderRequest& request, std::span<const RobotTrack> tracks,
                             RenderTimings* timings) const {
  return draw(request, tracks, kNoWorld, timings);
}

Image Renderer::render_image(const RenderRequest& request, const Scene& scene,
                             RenderTimings* timings) const {
  return draw(request, scene.tracks, scene.world, timings);
}

Image Renderer::draw(const RenderRequest& request, std::span<const RobotTrack> tracks,
                     const World& world, RenderTimings* timings) const {
  RenderTimings local;
  RenderTimings& t = timings != nullptr ? *timings : local;
  t = RenderTimings{};
  try {
    auto start = Clock::now();
    const Plan plan = detail::MakePlan(request, tracks, world, options_);
    const int k = options_.supersample;
    thread_local Layers layers;  // reused: see Mesh::clear
    BuildLayers(plan, tracks, world, k, layers);
    t.geometry_ms = MillisecondsSince(start);

    Image image;
    image.width_px = plan.layout.width_px;
    image.height_px = plan.layout.height_px;
    image.channels = 3;
    image.pixels.assign(static_cast<std::size_t>(image.width_px) * image.height_px * 3, 0);

    const int full_w = image.width_px * k, full_h = image.height_px * k;
    start = Clock::now();
    OffscreenContext* context = &ContextForThread(options_.backend);
    const int max_tile =
        std::max(k, (std::min(options_.max_tile_px, context->max_size_px()) / k) * k);
    const int tiles_x = (full_w + max_tile - 1) / max_tile,
              tiles_y = (full_h + max_tile - 1) / max_tile;
    const int tile_w = ((full_w + tiles_x - 1) / tiles_x + k - 1) / k * k;
    const int tile_h = ((full_h + tiles_y - 1) / tiles_y + k - 1) / k * k;
    context->bind(tile_w, tile_h);
    t.draw_ms += MillisecondsSince(start);
    for (int ty = 0; ty < tiles_y; ++ty) {
      for (int tx = 0; tx < tiles_x; ++tx) {
        start = Clock::now();
        DrawTile(context->gl(), layers, plan.layout.plot, k, tx * tile_w, ty * tile_h, tile_w,
                 tile_h);
        const RgbaView view = context->finish_and_read();
        t.draw_ms += MillisecondsSince(start);
        start = Clock::now();
        Downsample(view, k, tx * tile_w, ty * tile_h, image);
        t.readback_ms += MillisecondsSince(start);
        ++t.tiles;
      }
    }
    start = Clock::now();
    DrawTexts(plan, ResolvedFont(options_), image);
    t.text_ms = MillisecondsSince(start);
    return image;
  } catch (const std::bad_alloc&) {
    throw BackendError("memory", "out of memory while rendering");
  }
}

void Renderer::prepare_thread() const {
  RobotTrack track;
  track.id = "warm-up";
  track.x_m = {0.0, 0.5, 1.0};
  track.y_m = {0.0, 0.25, 0.0};
  track.theta_rad = {0.0, 0.0, 0.0};
  RenderRequest request;
  request.width_px = 200;
  request.height_px = 200;
  request.title = "warm-up";
  encode_png(render_image(request, std::span<const RobotTrack>(&track, 1)), options_.png);
}

std::vector<std::uint8_t> Renderer::render_png(const RenderRequest& request,
                                               std::span<const RobotTrack> tracks,
                                               RenderTimings* timings) const {
  return encode(draw(request, tracks, kNoWorld, timings), timings);
}

std::vector<std::uint8_t> Renderer::render_png(const RenderRequest& request, const Scene& scene,
                                               RenderTimings* timings) const {
  return encode(draw(request, scene.tracks, scene.world, timings), timings);
}

std::vector<std::uint8_t> Renderer::encode(const Image& image, RenderTimings* timings) const {
  RenderTimings local;
  RenderTimings& t = timings != nullptr ? *timings : local;
  const auto start = Clock::now();
  try {
    std::vector<std::uint8_t> png = encode_png(image, options_.png);
    t.encode_ms = MillisecondsSince(start);
    return png;
  } catch (const std::bad_alloc&) {
    throw BackendError("memory", "out of memory while encoding PNG");
  }
}

}  // namespace twomr::render
