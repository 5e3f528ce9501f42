#pragma once
// The request handler: method name -> typed params (twomr_protocol) -> the work, on the I/O
// thread for cheap bookkeeping, on the worker pool or a simulation's strand for everything else.
// No socket I/O here: answers go through the Reply.
#include <string>
#include <vector>

#include "reply.hpp"
#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::server {

class Session;
struct ServerCore;

void dispatch(Session& session, protocol::Request&& request, Reply reply);
// Names of the methods this build answers (sim.render only with the renderer).
std::vector<std::string> available_methods();
// Compares without an early exit, so the time taken does not tell how much of a guess was right.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace twomr::server
