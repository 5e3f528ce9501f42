#pragma once
// Scenario files and simulation configs read from JSON (docs/protocol.md "scenario", sim.create's
// params): the boundary where user input becomes a SimulationConfig. Every value is checked here,
// once, with the rules of the layer it belongs to (RobotParams::validate, ValidSolverOptions), and
// every error is an InputError whose field is the path, e.g. "robots[2].commands[0].torque".
// The shapes of results (states, trajectories) are protocol's: twomr/protocol/shapes.hpp.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "twomr/core/json_reader.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {

RobotSpec parse_robot_spec(const nlohmann::json& j, const std::string& path);      // "robots[0]"
SolverOptions parse_solver(const nlohmann::json& j, const std::string& path);      // "solver"
// {name?, robots, sample_dt?, solver?} as in sim.create; duplicate robot ids are an InputError.
SimulationConfig parse_simulation_config(const nlohmann::json& j, const std::string& path = "");
Scenario parse_scenario(const nlohmann::json& j);  // adds "duration" (and "description")

// The closed-loop part of a command, in a robot spec or in sim.command: "velocity" with "frame"
// (default "body"), or "waypoints" with "speed" and "tolerance"; nullopt if it has neither (the
// caller reads "torque" or "voltage"). Errors name the field ("waypoints[3][1]", "speed").
std::optional<Command> parse_closed_loop_command(JsonReader& reader);
// A robot spec's "controller" (docs/protocol.md "Controller"), checked.
ControllerConfig parse_controller(const JsonValue& value);

}  // namespace twomr::sim
