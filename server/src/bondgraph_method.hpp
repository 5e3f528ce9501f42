#pragma once
// bondgraph.simulate: any bond graph run to its end on the worker pool (never on an I/O thread),
// with the limits of simulations: max_step_s (checked by the parser), max_samples and the memory
// budget (checked once the graph is compiled and its outputs known, before it runs).
#include <nlohmann/json.hpp>

#include "reply.hpp"

namespace twomr::server {

class Session;
struct ServerCore;

void bondgraph_simulate(Session& session, ServerCore& core, const nlohmann::json& params, Reply& reply);

}  // namespace twomr::server
