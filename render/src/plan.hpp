#pragma once
// The plan of one picture: the validated request, the public Layout and everything the drawing
// stage needs (grid lines, texts and where they go, legend rows, footprint scale). Made on the
// CPU only; the GL stage and the text stage both read it.

#include <span>
#include <string>
#include <vector>

#include "twomr/render/renderer.hpp"

namespace twomr::render::detail {

struct TextItem {
  std::string text;
  int x_px = 0;  // left of the (possibly turned) text box
  int y_px = 0;  // top of the (possibly turned) text box
  int size_px = 0;
  Rgb colour;
  bool rotate_ccw = false;  // reads bottom to top
};

struct GridLine {
  double value_m = 0;
  int pixel = 0;  // image column (x lines) or row (y lines) the 1-px line covers
};

struct LegendRow {
  enum class Kind { robot, start_marker, footprint_marker, odometry, waypoint, more } kind = Kind::robot;
  std::size_t track = 0;  // for Kind::robot
  double swatch_x0_px = 0, swatch_x1_px = 0;
  double centre_y_px = 0;
};

struct Plan {
  Layout layout;
  double unit_px = 1;  // line widths scale with the picture: 1 at 800 px
  std::vector<GridLine> grid_x;
  std::vector<GridLine> grid_y;
  double tick_length_px = 0;
  std::vector<LegendRow> legend_rows;
  double scale_bar_x0_px = 0, scale_bar_x1_px = 0, scale_bar_y_px = 0;
  std::vector<double> footprint_scale;  // per entry of layout.drawn: >= 1 enlarges tiny robots
  std::vector<TextItem> texts;
  // The legend's marker rows are drawn as the plot draws them, in this colour, and the
  // footprint marker with this robot's proportions (one sample, heading along +x).
  Rgb marker_colour;
  RobotTrack legend_footprint;
  double legend_footprint_px_per_m = 0;
};

// Validates and lays out. Throws the errors documented on Renderer::layout.
Plan MakePlan(const RenderRequest& request, std::span<const RobotTrack> tracks,
              const World& world, const RenderOptions& options);

// Dash pattern of an odometry track, in units of Plan::unit_px.
inline constexpr double kDashOn = 6.0;
inline constexpr double kDashOff = 4.0;
// A waypoint: open circle of this radius and stroke (units of Plan::unit_px), heading tick to
// kWaypointTick from the centre.
inline constexpr double kWaypointRadius = 4.5;
inline constexpr double kWaypointStroke = 1.75;
inline constexpr double kWaypointTick = 9.0;
// Stroke widths of the world (units of Plan::unit_px).
inline constexpr double kWallWidth = 3.0;
inline constexpr double kArenaWidth = 2.0;
inline constexpr double kObstacleOutline = 1.5;

// Radius around a robot's centre that its footprint covers (body outline or wheels), m.
double FootprintExtent(const RobotTrack& track);
// Radial thickness of a drawn wheel divided by the wheel radius.
double WheelWidthPerRadius();

}  // namespace twomr::render::detail
