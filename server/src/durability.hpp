#pragma once
// Simulations that survive (docs/protocol.md "Durability"): sim.snapshot, sim.fork,
// sim.create {snapshot}, the log every simulation keeps, and the restore of a state directory.
#include <string>
#include <vector>

#include "reply.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/scenario/sim_log.hpp"

namespace twomr::server {

struct ServerCore;
class SimActor;

// The log of a simulation just built at t = 0, written to the state directory if there is one.
void start_log(SimActor& actor);

// sim.create {snapshot}: replayed on a worker; refused (-32602 "snapshot") unless it reproduces
// its time and state hash.
void create_from_snapshot(ServerCore& core, sim::Snapshot snapshot, const Reply& reply);

// Every log in the state directory replayed and registered under its id, paused. Returns what
// happened, one line per file (restored, a torn record dropped, refused and why, by file and line).
std::vector<std::string> restore_state_dir(ServerCore& core);

namespace sim_methods {
void snapshot(SimActor& actor, protocol::SimRefParams params, Reply reply);
void fork(SimActor& actor, protocol::SimForkParams params, Reply reply);
}  // namespace sim_methods

}  // namespace twomr::server
