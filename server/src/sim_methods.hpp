#pragma once
// The methods on one existing simulation, each a job on its actor's strand (sim_actor.hpp): what
// the request does, checked against the simulation as it is when its turn comes.
#include "reply.hpp"
#include "twomr/protocol/requests.hpp"

namespace twomr::server {

class SimActor;

namespace sim_methods {

void destroy(SimActor& actor, protocol::SimRefParams params, Reply reply);
void command(SimActor& actor, protocol::SimCommandParams params, Reply reply);
void step(SimActor& actor, protocol::SimStepParams params, Reply reply);
void run(SimActor& actor, protocol::SimRunParams params, Reply reply);
void pause(SimActor& actor, protocol::SimRefParams params, Reply reply);
void state(SimActor& actor, protocol::SimStateParams params, Reply reply);
void trajectory(SimActor& actor, protocol::SimTrajectoryParams params, Reply reply);
void render(SimActor& actor, protocol::SimRenderParams params, Reply reply);
void subscribe(SimActor& actor, protocol::SimSubscribeParams params, Reply reply);
// Ends a subscription the connection has already let go of (no answer: sim.unsubscribe answers
// on the connection's side).
void unsubscribe(SimActor& actor, std::string subscription);

}  // namespace sim_methods
}  // namespace twomr::server
