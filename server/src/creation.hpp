#pragma once
// The methods that build simulations: sim.create (registered under a new id) and scenario.run
// (run to its end at once, registered only with keep: true). A place in the registry and the
// memory the simulation is estimated to need are taken before anything is built, as RAII owners:
// a creation that fails, at whatever point, gives both back before it is answered.
#include "reply.hpp"
#include "twomr/protocol/requests.hpp"

namespace twomr::server {

struct ServerCore;

void create_simulation(ServerCore& core, protocol::SimCreateParams params, const Reply& reply);
void run_scenario(ServerCore& core, protocol::ScenarioRunParams params, const Reply& reply);

}  // namespace twomr::server
