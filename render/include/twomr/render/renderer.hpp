#pragma once
// Top-view pictures of robot trajectories, for reports.
//
// The picture: equal scale on both axes, a grid at 1-2-5 spacing with tick labels in metres and
// axis titles, each robot's path in its own colour (Okabe-Ito, then Paul Tol's "muted" set), a
// start marker (square) at the first sample, the robot's footprint at the last sample (body
// outline, heading line, the three wheels as rectangles at alpha = 90, 210, 330 deg, 2 r_w long,
// axle radial), the odometry track dashed and the waypoints as open circles in the robot's
// colour, the world (arena bounds, walls, obstacles) under it all, a legend with the robot ids
// and a scale bar where they cover nothing drawn.
//
// Geometry is drawn with OpenGL into an off-screen buffer `supersample` times larger in each
// direction, then box-filtered down (anti-aliasing that is exact and repeatable); text is drawn
// with FreeType at the final resolution, over the filtered picture. Large pictures are drawn in
// tiles so that a context's buffer stays at most max_tile_px square.
//
// Thread safety: a Renderer is immutable; any number of threads may call it at once. Each thread
// keeps its own OpenGL context and FreeType library (thread_local), created on first use and
// released when the thread ends.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "twomr/render/offscreen_context.hpp"
#include "twomr/render/png.hpp"
#include "twomr/render/scene.hpp"

namespace twomr::render {

struct RenderOptions {
  RenderLimits limits;
  PngOptions png;
  int supersample = 2;     // 1..4: geometry is drawn at this many times the final resolution
  int max_tile_px = 2048;  // side of the largest off-screen buffer one thread keeps
  std::string font_path;   // TrueType font for all text; "": default_font_path()
  OffscreenBackend backend = OffscreenBackend::automatic;
};

// DejaVu Sans from fonts-dejavu-core (set when the library is configured: TWOMR_RENDER_FONT).
std::string default_font_path();

// Colours of the picture (the palette is public so tests and clients can match pixels).
namespace style {
inline constexpr Rgb background{255, 255, 255};
inline constexpr Rgb grid{222, 222, 222};
inline constexpr Rgb frame{90, 90, 90};
inline constexpr Rgb text{34, 34, 34};
inline constexpr Rgb wheel{48, 48, 48};
inline constexpr Rgb wall{96, 96, 96};        // walls, the arena's bounds, obstacle outlines
inline constexpr Rgb obstacle{214, 214, 214}; // inside of an obstacle
// Start and footprint markers in the legend when more than one robot is drawn (with one robot
// they take its colour, like the markers in the plot).
inline constexpr Rgb legend_marker{150, 150, 150};
}  // namespace style

// Colour of the robot at this index of the track list passed to render (not of the selection, so
// a robot keeps its colour when others are left out). 17 distinct colours, then they repeat.
Rgb robot_colour(std::size_t track_index);
std::size_t palette_size();

// Final-image pixel rectangle [x0, x1) x [y0, y1), y down.
struct PixelRect {
  double x0_px = 0, y0_px = 0, x1_px = 0, y1_px = 0;
  bool contains(double x_px, double y_px) const {
    return x_px >= x0_px && x_px < x1_px && y_px >= y0_px && y_px < y1_px;
  }
};

// World (m) to final-image pixel mapping. Pixel (i, j) covers [i, i+1) x [j, j+1), so its centre
// is (i + 0.5, j + 0.5); a world point lands in pixel (floor(x_px), floor(y_px)).
struct WorldToPixel {
  double window_x0_m = 0;     // world X at the plot's left edge
  double window_y1_m = 0;     // world Y at the plot's top edge
  double scale_px_per_m = 1;  // same on both axes
  double plot_x0_px = 0;      // the plot's left edge in the image
  double plot_y0_px = 0;      // the plot's top edge in the image

  std::array<double, 2> operator()(double x_m, double y_m) const {
    return {plot_x0_px + (x_m - window_x0_m) * scale_px_per_m,
            plot_y0_px + (window_y1_m - y_m) * scale_px_per_m};
  }
};

// Where everything goes; computed from the request and tracks alone (no OpenGL), so a caller can
// predict which pixel shows which world point.
struct Layout {
  int width_px = 0;
  int height_px = 0;
  PixelRect plot;                    // the area inside the frame, where the world is drawn
  std::array<double, 4> window_m{};  // world rectangle the plot shows, after widening
  WorldToPixel to_pixel;
  double grid_step_m = 0;          // 1, 2 or 5 times a power of ten
  double scale_bar_m = 0;          // 0 when there is no scale bar
  bool decorations = false;        // labels, legend and scale bar (off for tiny pictures)
  PixelRect legend;                // empty when there is no legend
  PixelRect scale_bar;             // the scale bar with its label; empty when none
  bool legend_outside = false;     // the legend is beside or below the plot, not inside it
  double font_px = 0;              // text size (em height)
  double path_width_px = 0;        // stroke width of a trajectory
  std::vector<std::size_t> drawn;  // indices into the tracks, in drawing order
};

// Time spent in each stage of one picture (milliseconds), for the benchmark.
struct RenderTimings {
  double geometry_ms = 0;  // validation, layout and tessellation on the CPU
  double draw_ms = 0;      // OpenGL submission and rasterisation (ends with glFinish)
  double readback_ms = 0;  // taking the colour buffer and box-filtering it down
  double text_ms = 0;      // FreeType labels and legend text
  double encode_ms = 0;    // PNG encoding (render_png only)
  int tiles = 0;
};

class Renderer {
 public:
  explicit Renderer(RenderOptions options = {});

  // Validates the request against the tracks and lays the picture out. Throws InvalidRequest,
  // LimitExceeded, UnknownRobot (see errors.hpp), BackendError if the font cannot be loaded.
  Layout layout(const RenderRequest& request, std::span<const RobotTrack> tracks) const;
  Layout layout(const RenderRequest& request, const Scene& scene) const;

  // The picture as RGB pixels, rows top-down. Its size is the Layout's (the request's, unless
  // the request lets the scene choose one side).
  Image render_image(const RenderRequest& request, std::span<const RobotTrack> tracks,
                     RenderTimings* timings = nullptr) const;
  Image render_image(const RenderRequest& request, const Scene& scene,
                     RenderTimings* timings = nullptr) const;

  // The picture as PNG bytes (8-bit RGB).
  std::vector<std::uint8_t> render_png(const RenderRequest& request,
                                       std::span<const RobotTrack> tracks,
                                       RenderTimings* timings = nullptr) const;
  std::vector<std::uint8_t> render_png(const RenderRequest& request, const Scene& scene,
                                       RenderTimings* timings = nullptr) const;

  // Creates the calling thread's OpenGL context and font and compiles llvmpipe's shaders by
  // drawing one small picture (the first picture on a thread costs a few hundred ms; later ones
  // do not). Optional: a server may call it once on each worker thread at start-up.
  void prepare_thread() const;

  const RenderOptions& options() const { return options_; }

 private:
  Image draw(const RenderRequest& request, std::span<const RobotTrack> tracks, const World& world,
             RenderTimings* timings) const;
  std::vector<std::uint8_t> encode(const Image& image, RenderTimings* timings) const;
  RenderOptions options_;
};

}  // namespace twomr::render
