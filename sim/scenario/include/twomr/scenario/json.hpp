#pragma once
// JSON shapes shared by the CLI and the server (docs/protocol.md "Data shapes"). Parsing throws
// InputError whose field is a path such as "robots[2].commands[0].torque".
#include <nlohmann/json.hpp>

#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {

RobotSpec parse_robot_spec(const nlohmann::json& j, const std::string& path);      // "robots[0]"
SolverOptions parse_solver(const nlohmann::json& j, const std::string& path);      // "solver"
// {name?, robots, sample_dt?, solver?} as in sim.create; duplicate robot ids are an InputError.
SimulationConfig parse_simulation_config(const nlohmann::json& j, const std::string& path = "");
Scenario parse_scenario(const nlohmann::json& j);  // adds "duration"

// The members of a robot state, each once, as visit(key, value) with value a double, a Vec3, the
// id string or the EnergyState (whose own members the second overload lists). to_json builds its
// object from these lists and protocol's text writer walks them, so the field list is written only
// here. They come in ascending key order because that is the order in which nlohmann's std::map
// objects dump, and the text writer must emit exactly those bytes without sorting anything.
template <class Visit>
void for_each_member(const EnergyState& energy, Visit&& visit) {
  visit("dissipated", energy.dissipated_J);
  visit("stored", energy.stored_J);
  visit("supplied", energy.supplied_J);
}

template <class Visit>
void for_each_member(const RobotState& state, Visit&& visit) {
  const RobotObservation& o = state.obs;
  visit("current", o.current_A);
  visit("energy", o.energy);
  visit("id", state.id);
  visit("pose", o.pose);
  visit("slip", o.slip_m_s);
  visit("t", state.t_s);
  visit("velocity", o.velocity);
  visit("wheel_speed", o.wheel_speed_rad_s);
}

nlohmann::json to_json(const RobotState& state);
nlohmann::json to_json(const Trajectory& trajectory);
nlohmann::json to_json(const ScenarioResult& result, bool with_trajectories = true);
nlohmann::json to_json(const RobotParams& params);

}  // namespace twomr::sim
