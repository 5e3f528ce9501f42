#pragma once
// JSON shapes shared by the CLI and the server (protocol.md "Data shapes"). Parsing throws
// InputError whose field is a path such as "robots[2].commands[0].torque".
#include <nlohmann/json.hpp>

#include "twomr/sim/simulation.hpp"

namespace twomr::sim {

RobotSpec parse_robot_spec(const nlohmann::json& j, const std::string& path);      // "robots[0]"
SolverOptions parse_solver(const nlohmann::json& j, const std::string& path);      // "solver"
// {name?, robots, sample_dt?, solver?} as in sim.create; duplicate robot ids are an InputError.
SimulationConfig parse_simulation_config(const nlohmann::json& j, const std::string& path = "");
Scenario parse_scenario(const nlohmann::json& j);  // adds "duration"

nlohmann::json to_json(const RobotState& state);
nlohmann::json to_json(const Trajectory& trajectory);
nlohmann::json to_json(const ScenarioResult& result, bool with_trajectories = true);
nlohmann::json to_json(const RobotParams& params);

}  // namespace twomr::sim
