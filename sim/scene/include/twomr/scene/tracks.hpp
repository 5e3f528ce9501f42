#pragma once
// The one bridge from simulations to render's tracks, on the callers' side (twomr-server, twomr-sim,
// the Python module), so that the render library stays free of simulation code.
#include <stdexcept>
#include <vector>

#include "twomr/render/scene.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::render {

// The robot's geometry (L, r_w, the body's footprint radius) comes from its resolved parameters.
inline RobotTrack track_from(const sim::Trajectory& trajectory, const sim::RobotSpec& spec) {
  const sim::RobotParams params = sim::resolve_params(spec);
  RobotTrack track;
  track.id = trajectory.id;
  track.x_m = trajectory.x_m;
  track.y_m = trajectory.y_m;
  track.theta_rad = trajectory.theta_rad;
  track.wheel_distance_m = params.L;
  track.wheel_radius_m = params.rw;
  track.body_radius_m = params.body_radius;
  return track;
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
  for (std::size_t i = 0; i < trajectories.size(); ++i) tracks.push_back(track_from(trajectories[i], specs[i]));
  return tracks;
}

inline std::vector<RobotTrack> tracks_from(const sim::Simulation& simulation) {
  std::vector<RobotTrack> tracks;
  for (const sim::Trajectory& trajectory : simulation.trajectories()) {
    tracks.push_back(track_from(trajectory, simulation.robot_spec(trajectory.id)));
  }
  return tracks;
}

}  // namespace twomr::render
