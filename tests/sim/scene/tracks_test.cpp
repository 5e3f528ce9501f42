// A simulation becomes the renderer's tracks with everything the picture shows of it: the true
// path, the firmware's odometry sampled with it, and the waypoints of its path commands, those
// of the spec and those sent later; and the waypoints are then drawn where they are.
#include "twomr/scene/tracks.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace twomr {
namespace {

sim::Command path(std::vector<sim::Waypoint> points) {
  sim::Command c;
  c.kind = sim::CommandKind::waypoints;
  c.waypoints = std::move(points);
  c.speed_m_s = 0.3;
  c.tolerance_m = 0.02;
  return c;
}

sim::SimulationConfig square_path() {
  sim::RobotSpec r;
  r.id = "r";
  r.commands = {path({{0.3, 0.0, 0.0, 0}, {0.3, 0.3, 0.0, 0}, {0.0, 0.3, 1.0, 1}})};
  sim::SimulationConfig config;
  config.sample_dt_s = 0.01;
  config.robots = {r};
  return config;
}

TEST(SceneTracks, OdometryAndWaypointsComeWithTheTrack) {
  sim::Simulation simulation(square_path());
  simulation.advance_to(1.0);
  sim::Command later = path({{-0.2, 0.1, 0.0, 0}});
  simulation.send_command("r", 1.0, later);
  simulation.advance_to(2.0);
  const std::vector<render::RobotTrack> tracks = render::tracks_from(simulation);
  ASSERT_EQ(tracks.size(), 1u);
  const render::RobotTrack& t = tracks[0];
  const sim::Trajectory trajectory = simulation.trajectory("r");
  EXPECT_EQ(t.x_m, trajectory.x_m);
  EXPECT_EQ(t.odometry_x_m, trajectory.odometry_x_m);
  EXPECT_EQ(t.odometry_y_m, trajectory.odometry_y_m);
  EXPECT_EQ(t.odometry_x_m.size(), t.x_m.size());
  // The spec's three and the one sent later, the heading only where one was asked for.
  ASSERT_EQ(t.waypoints.size(), 4u);
  EXPECT_EQ(t.waypoints[1].x_m, 0.3);
  EXPECT_EQ(t.waypoints[1].y_m, 0.3);
  EXPECT_FALSE(t.waypoints[1].theta_rad.has_value());
  ASSERT_TRUE(t.waypoints[2].theta_rad.has_value());
  EXPECT_EQ(*t.waypoints[2].theta_rad, 1.0);
  EXPECT_EQ(t.waypoints[3].x_m, -0.2);

  // A scenario's result: the waypoints of the specs.
  const std::vector<render::RobotTrack> from_result =
      render::tracks_from(std::vector<sim::Trajectory>{trajectory}, square_path().robots);
  ASSERT_EQ(from_result[0].waypoints.size(), 3u);
  EXPECT_EQ(from_result[0].odometry_y_m, trajectory.odometry_y_m);
}

TEST(SceneTracks, WaypointsAreDrawnWhereTheyAre) {
  sim::Simulation simulation(square_path());
  simulation.advance_to(0.5);  // not yet at the corners: the rings stand alone
  const std::vector<render::RobotTrack> tracks = render::tracks_from(simulation);
  const render::Renderer renderer;
  const render::RenderRequest request;
  const render::Layout layout = renderer.layout(request, tracks);
  const render::Image image = render::decode_png(renderer.render_png(request, tracks));
  // The fitted view holds every waypoint, and a ring of 4.5 px around each shows the colour.
  for (const render::Waypoint& w : tracks[0].waypoints) {
    EXPECT_GE(w.x_m, layout.window_m[0]);
    EXPECT_LE(w.x_m, layout.window_m[2]);
    EXPECT_GE(w.y_m, layout.window_m[1]);
    EXPECT_LE(w.y_m, layout.window_m[3]);
    const auto c = layout.to_pixel(w.x_m, w.y_m);
    const render::Rgb colour = render::robot_colour(0);
    int best = 255;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const std::uint8_t* p = image.at(static_cast<int>(c[0] + 4.5) + dx, static_cast<int>(c[1]) + dy);
        best = std::min(best, std::max({std::abs(p[0] - colour.r), std::abs(p[1] - colour.g), std::abs(p[2] - colour.b)}));
      }
    }
    EXPECT_LE(best, 60) << w.x_m << ", " << w.y_m;
  }
}

}  // namespace
}  // namespace twomr
