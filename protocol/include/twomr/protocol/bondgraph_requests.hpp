#pragma once
// bondgraph.simulate's params (docs/protocol.md "bondgraph.simulate"): {graph, inputs?, duration,
// sample_dt?, solver?, outputs?}, read by the scenario layer's spec reader (bond_graph_run.hpp)
// and checked against the server's limits. Every error is -32602 naming the field
// ("graph.elements.J1.inertance", "inputs.tau[1][0]", "solver.method"), or -32006 naming the limit.
#include <cstddef>

#include <nlohmann/json.hpp>

#include "twomr/protocol/requests.hpp"
#include "twomr/scenario/bond_graph_run.hpp"

namespace twomr::protocol {

struct BondGraphSimulateParams {
  sim::BondGraphRunSpec spec;
};

// Checks duration against max_step_s (-32006); samples and memory are the server's to check, once
// the graph is compiled and the number of outputs known.
BondGraphSimulateParams parse_bondgraph_simulate(const nlohmann::json& params, const RequestLimits& limits);

}  // namespace twomr::protocol
