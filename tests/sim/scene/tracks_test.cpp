// A simulation becomes the renderer's tracks with everything the picture shows of it: the true
// path, the firmware's odometry sampled with it, and the waypoints of its path commands, those
// of the spec and those sent later; and the waypoints are then drawn where they are. Its scene
// brings its world: the pictures of scenarios/arena-swarm.json and head-on.json show the arena's
// sides, the walls and the obstacles where they are, in a fitted view that holds them all.
#include "twomr/scene/tracks.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "render_test_util.hpp"
#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"
#include "twomr/scenario/json.hpp"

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

sim::Scenario load_scenario(const std::string& name) {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/scenarios/" + name + ".json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return sim::parse_scenario(nlohmann::json::parse(in));
}

// The picture of a scenario's first moments (the world is what is checked, not the paths).
void ExpectWorldInPicture(const std::string& name, std::size_t walls, std::size_t discs, std::size_t polygons) {
  sim::Scenario scenario = load_scenario(name);
  scenario.duration_s = 0.2;
  const sim::ScenarioResult result = sim::run_scenario(scenario);
  const render::Scene scene = render::scene_from(result, scenario);
  ASSERT_EQ(scene.tracks.size(), scenario.config.robots.size());
  ASSERT_EQ(scene.world.arena_m, scenario.config.world->arena);
  ASSERT_EQ(scene.world.walls.size(), walls);
  ASSERT_EQ(scene.world.discs.size(), discs);
  ASSERT_EQ(scene.world.polygons.size(), polygons);

  const render::Renderer renderer;
  const render::RenderRequest request;
  const render::Layout layout = renderer.layout(request, scene);
  EXPECT_TRUE(render::testing::WindowHoldsWorld(layout, scene.world)) << name;
  const render::Image image = render::decode_png(renderer.render_png(request, scene));
  EXPECT_EQ(render::testing::MissingWorld(image, layout, scene.world), std::vector<std::string>{}) << name;

  // The same tracks in the same window without the world: the check above sees the difference.
  render::RenderRequest same_window = request;
  same_window.window_m = layout.window_m;
  const render::Scene bare{scene.tracks, {}};
  const render::Image without = render::decode_png(renderer.render_png(same_window, bare));
  EXPECT_EQ(render::testing::MissingWorld(without, renderer.layout(same_window, bare), scene.world).size(),
            (scene.world.arena_m ? 4 : 0) + walls + discs + polygons)
      << name;
}

TEST(SceneWorld, ArenaSwarmShowsTheArenaTheWallAndTheObstacles) { ExpectWorldInPicture("arena-swarm", 1, 1, 1); }

TEST(SceneWorld, HeadOnShowsItsCorridor) { ExpectWorldInPicture("head-on", 2, 0, 0); }

TEST(SceneWorld, ALiveSimulationBringsItsWorld) {
  const sim::Scenario scenario = load_scenario("arena-swarm");
  sim::Simulation simulation(scenario.config);
  simulation.advance_to(0.05);
  const render::Scene scene = render::scene_from(simulation);
  EXPECT_EQ(scene.tracks.size(), 50u);
  const sim::World& world = *scenario.config.world;
  ASSERT_EQ(scene.world.walls.size(), 1u);
  EXPECT_EQ(scene.world.walls[0].name, world.walls[0].name);
  EXPECT_EQ(scene.world.walls[0].from_m, world.walls[0].from);
  EXPECT_EQ(scene.world.walls[0].to_m, world.walls[0].to);
  ASSERT_EQ(scene.world.discs.size(), 1u);
  EXPECT_EQ(scene.world.discs[0].centre_m, world.obstacles[0].center);
  EXPECT_EQ(scene.world.discs[0].radius_m, world.obstacles[0].radius_m);
  ASSERT_EQ(scene.world.polygons.size(), 1u);
  EXPECT_EQ(scene.world.polygons[0].corners_m, world.obstacles[1].polygon);
  // Without a world, nothing.
  sim::Simulation plain(square_path());
  EXPECT_TRUE(render::scene_from(plain).world.empty());
}

}  // namespace
}  // namespace twomr
