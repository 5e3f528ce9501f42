#pragma once
// Plain input types of the renderer. render/ does not depend on sim/: the server copies a
// simulation's trajectories into RobotTrack values and the protocol's render params into a
// RenderRequest. Geometry follows docs/model.md "Geometry" (wheels at alpha = 90, 210, 330 deg, at
// distance L from the centre, axle radial).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace twomr::render {

// A point the robot was asked to drive through (world frame), drawn as an open circle in the
// robot's colour, with a tick along the heading when one was asked for.
struct Waypoint {
  double x_m = 0;
  double y_m = 0;
  std::optional<double> theta_rad;  // heading asked for at the waypoint (rad), if any
};

// One robot's sampled path in the world frame, oldest sample first. The last sample is the pose
// at which the footprint is drawn. x_m, y_m and theta_rad must have the same length (may be 0).
struct RobotTrack {
  std::string id;                  // robot id, shown in the legend
  std::vector<double> x_m;         // world X of each sample (m)
  std::vector<double> y_m;         // world Y of each sample (m)
  std::vector<double> theta_rad;   // heading of each sample, CCW from world X to body x (rad)
  double wheel_distance_m = 0.05;  // L: wheel centre distance from the body centre (m), >= 0
  double wheel_radius_m = 0.04;    // r_w (m), >= 0; a wheel is drawn 2 r_w long
  double body_radius_m = 0.10;     // radius of the body outline (m), >= 0 (0: no outline)
  // Where the robot believes it is (dead reckoning from its wheel encoders), world frame, one
  // point per sample or any other count; drawn dashed in the robot's colour. Both empty: none.
  std::vector<double> odometry_x_m;
  std::vector<double> odometry_y_m;
  std::vector<Waypoint> waypoints;  // in the order they are to be reached
};

// The world the robots move in (world frame, metres). Everything is drawn under the paths, and a
// fitted view includes all of it.
struct WorldSegment {  // a wall: a thick dark line
  std::string name;
  std::array<double, 2> from_m{};
  std::array<double, 2> to_m{};
};
struct WorldDisc {  // a round obstacle, filled
  std::string name;
  std::array<double, 2> centre_m{};
  double radius_m = 0;  // > 0
};
struct WorldPolygon {  // an obstacle with straight sides, filled; at least 3 corners, any winding
  std::string name;
  std::vector<std::array<double, 2>> corners_m;
};
struct World {
  std::optional<std::array<double, 4>> arena_m;  // [x0, y0, x1, y1], x0 < x1, y0 < y1: its bounds
  std::vector<WorldSegment> walls;
  std::vector<WorldDisc> discs;
  std::vector<WorldPolygon> polygons;
  bool empty() const { return !arena_m && walls.empty() && discs.empty() && polygons.empty(); }
};

// Everything one picture shows: the robots' tracks (their order fixes their colours) and the world.
struct Scene {
  std::vector<RobotTrack> tracks;
  World world;
};

// Image size limits of one picture. Larger requests throw LimitExceeded (server: -32006).
struct RenderLimits {
  int min_width_px = 16;  // smaller: InvalidRequest (protocol: -32602)
  int min_height_px = 16;
  int max_width_px = 4096;  // larger: LimitExceeded (protocol: -32006)
  int max_height_px = 4096;
};

struct RenderRequest {
  int width_px = 800;
  int height_px = 800;
  // [x0, y0, x1, y1] in metres, x0 < x1 and y0 < y1. The whole window is shown; the shorter side
  // is widened (centred) to keep one scale on both axes. Absent: fit every selected trajectory and
  // footprint with a margin.
  std::optional<std::array<double, 4>> window_m;
  // Ids of the robots to draw, in any order; absent: all tracks. An id without a track throws
  // UnknownRobot with field "robots[i]".
  std::optional<std::vector<std::string>> robots;
  std::string title;  // optional caption above the plot (e.g. the simulation's name); "" for none
  // Which side of the canvas is chosen from the scene: with `width_from_scene` only height_px is
  // used and the width is the one that gives the plot the aspect of the window it shows (so a
  // wide scene gets a wide canvas), and likewise `height_from_scene`. The chosen side stays
  // within RenderLimits. For callers that were given only one of width and height.
  enum class Canvas { as_given, width_from_scene, height_from_scene };
  Canvas canvas = Canvas::as_given;
};

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

}  // namespace twomr::render
