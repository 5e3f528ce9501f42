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
};

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

}  // namespace twomr::render
