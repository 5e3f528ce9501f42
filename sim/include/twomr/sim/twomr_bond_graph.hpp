#pragma once
// The TWOMR assembled from subsystem bond graphs (model.md section 4) and run by the bond-graph
// engine. Implemented in src/twomr_bond_graph.cpp.
#include <memory>

#include <nlohmann/json.hpp>

#include "twomr/sim/robot.hpp"

namespace twomr::sim {

class BondGraph;

// The robot's bond graph, assembled from motor, gear, wheel/ground, body, yaw and pose builders.
BondGraph build_twomr_bond_graph(Drive drive, const RobotParams& params);
// A RobotModel running the compiled bond graph (validated params; throws InputError).
std::unique_ptr<RobotModel> make_bond_graph_robot(Drive drive, const RobotParams& params);
// The engine's JSON exchange format of the robot's bond graph, with assigned causality and states
// (docs/bondgraph-format.md); what model.describe returns.
nlohmann::json describe_twomr_bond_graph(Drive drive, const RobotParams& params);

}  // namespace twomr::sim
