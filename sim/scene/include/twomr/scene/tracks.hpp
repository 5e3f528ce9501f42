#pragma once
// The one bridge from simulations to render's scenes (tracks and world), on the callers' side
// (twomr-server, twomr-sim, the Python module), so that the render library stays free of
// simulation code. Callers draw scene_from(...), so a picture always shows the world it ran in.
#include <optional>
#include <stdexcept>
#include <vector>

#include "twomr/render/scene.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::render {

inline Waypoint waypoint_from(const sim::Waypoint& w) {
  Waypoint out{w.x_m, w.y_m, std::nullopt};
  if (w.has_theta != 0) out.theta_rad = w.theta_rad;
  return out;
}

// The robot's geometry (L, r_w, the body's footprint radius) comes from its resolved parameters.
// The odometry is the firmware's dead reckoning, sampled with the true pose; `waypoints` are those
// of the robot's path commands.
inline RobotTrack track_from(const sim::Trajectory& trajectory, const sim::RobotSpec& spec,
                             const std::vector<sim::Waypoint>& waypoints) {
  const sim::RobotParams params = sim::resolve_params(spec);
  RobotTrack track;
  track.id = trajectory.id;
  track.x_m = trajectory.x_m;
  track.y_m = trajectory.y_m;
  track.theta_rad = trajectory.theta_rad;
  track.wheel_distance_m = params.L;
  track.wheel_radius_m = params.rw;
  track.body_radius_m = params.body_radius;
  track.odometry_x_m = trajectory.odometry_x_m;
  track.odometry_y_m = trajectory.odometry_y_m;
  for (const sim::Waypoint& w : waypoints) track.waypoints.push_back(waypoint_from(w));
  return track;
}

// The waypoints of the path commands in a robot's spec, in the spec's order (a scenario's robots
// are given every command in their spec).
inline std::vector<sim::Waypoint> spec_waypoints(const sim::RobotSpec& spec) {
  std::vector<sim::Waypoint> out;
  for (const sim::Command& command : spec.commands) {
    if (command.kind == sim::CommandKind::waypoints) {
      out.insert(out.end(), command.waypoints.begin(), command.waypoints.end());
    }
  }
  return out;
}

// Trajectories and specs in the same order, as in a ScenarioResult and its Scenario.
inline std::vector<RobotTrack> tracks_from(const std::vector<sim::Trajectory>& trajectories,
                                           const std::vector<sim::RobotSpec>& specs) {
  if (trajectories.size() != specs.size()) {
    throw std::logic_error("tracks_from: " + std::to_string(trajectories.size()) + " trajectories for " +
                           std::to_string(specs.size()) + " robots");
  }
  std::vector<RobotTrack> tracks;
  tracks.reserve(trajectories.size());
  for (std::size_t i = 0; i < trajectories.size(); ++i) {
    tracks.push_back(track_from(trajectories[i], specs[i], spec_waypoints(specs[i])));
  }
  return tracks;
}

// A live simulation: its waypoints include the path commands sent after creation.
inline std::vector<RobotTrack> tracks_from(const sim::Simulation& simulation) {
  std::vector<RobotTrack> tracks;
  for (const sim::Trajectory& trajectory : simulation.trajectories()) {
    tracks.push_back(track_from(trajectory, simulation.robot_spec(trajectory.id), simulation.waypoints(trajectory.id)));
  }
  return tracks;
}

// The simulation's world as the renderer draws it: the arena's bounds, the walls, and each
// obstacle as a disc or a polygon (sim::World has already checked every element).
inline World world_from(const sim::World& world) {
  World out;
  out.arena_m = world.arena;
  for (const sim::Wall& wall : world.walls) out.walls.push_back({wall.name, wall.from, wall.to});
  for (const sim::Obstacle& obstacle : world.obstacles) {
    if (obstacle.is_disc()) {
      out.discs.push_back({obstacle.name, obstacle.center, obstacle.radius_m});
    } else {
      out.polygons.push_back({obstacle.name, obstacle.polygon});
    }
  }
  return out;
}

inline World world_from(const std::optional<sim::World>& world) { return world ? world_from(*world) : World{}; }

// A scenario's result: its tracks (trajectories and specs in the same order) and its world.
inline Scene scene_from(const std::vector<sim::Trajectory>& trajectories, const sim::SimulationConfig& config) {
  return Scene{tracks_from(trajectories, config.robots), world_from(config.world)};
}

inline Scene scene_from(const sim::ScenarioResult& result, const sim::Scenario& scenario) {
  return scene_from(result.trajectories, scenario.config);
}

// A live simulation: its tracks so far and its world.
inline Scene scene_from(const sim::Simulation& simulation) {
  return Scene{tracks_from(simulation), world_from(simulation.world())};
}

}  // namespace twomr::render
