#pragma once
// The TWOMR assembled from subsystem bond graphs (docs/model.md "Bond graph") and run by the bond-graph
// engine. Implemented in src/twomr_bond_graph.cpp.
#include <memory>

#include <nlohmann/json.hpp>

#include "twomr/robot/robot.hpp"

namespace twomr::sim {

class BondGraph;

// How a wheel's inertia enters the graph: folded by hand into its motor shaft's inertia
// (J_m + J_w/N^2, the graph robots run), or as an I of its own on the wheel shaft, in derivative
// causality, which the compiler eliminates by reflecting it through the gear
// (docs/bondgraph-format.md, "Derivative causality and algebraic loops").
enum class WheelInertia { folded, separate };
// The robot's bond graph, assembled from motor, gear, wheel/ground, body, yaw and pose builders.
BondGraph build_twomr_bond_graph(Drive drive, const RobotParams& params,
                                 WheelInertia wheel_inertia = WheelInertia::folded);
// The immutable part of a bond-graph robot: its compiled plan (graph, names, evaluation plans),
// where the observed bonds and states are, its drive and parameters. Robots made from one share
// it and each own only their inputs and workspace. Throws InputError for bad params.
struct BondGraphRobotPlan;
std::shared_ptr<const BondGraphRobotPlan> compile_bond_graph_robot(Drive drive, const RobotParams& params);
// A RobotModel on a shared plan: its own inputs (zero) and workspace, no compilation.
std::unique_ptr<RobotModel> make_bond_graph_robot(std::shared_ptr<const BondGraphRobotPlan> plan);
// A RobotModel running a bond graph compiled for it alone (validated params; throws InputError).
// make_robot_model shares plans between robots instead.
std::unique_ptr<RobotModel> make_bond_graph_robot(Drive drive, const RobotParams& params);
// The shared plan a bond-graph robot runs (robots sharing one give the same pointer); nullptr for
// a model of another kind.
const BondGraphRobotPlan* shared_plan_of(const RobotModel& model);
// The engine's JSON exchange format of the robot's bond graph, with assigned causality and states
// (docs/bondgraph-format.md); what model.describe returns.
nlohmann::json describe_twomr_bond_graph(Drive drive, const RobotParams& params);
// The same with the wheel inertia as the paper draws it (WheelInertia::separate: an I on each
// wheel shaft and one on each motor shaft, joined by the gear): the graph as drawn, with the
// causality the compiler assigned (each wheel inertia in derivative causality), the states it
// integrates, and its report (path "eliminated", each wheel inertia reflected onto its motor
// shaft: ratio 1/N, reflected Jw/N^2, total Jm + Jw/N^2, the inertia the folded graph is given).
// Members "wheel_inertia" ("folded" or "separate") and "report" come on top of the folded one's.
nlohmann::json describe_twomr_bond_graph(Drive drive, const RobotParams& params, WheelInertia wheel_inertia);

}  // namespace twomr::sim
