#pragma once
// The method table: one entry per JSON-RPC method, binding its name to the parsing of its params
// (twomr_protocol) and its handler. dispatch() is the one place a request meets its method: the
// token check, the lookup, and the answer to whatever the handler throws (rpc_errors.hpp).
// Handlers do cheap bookkeeping on the I/O thread and hand everything else to the worker pool or
// to a simulation's strand. No socket I/O here: answers go through the Reply.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reply.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/protocol/requests.hpp"

namespace twomr::server {

class Session;
struct ServerCore;

struct MethodEntry {
  protocol::Method method;
  // Parses params and starts the work; throws for an answer that is an error. It may move from
  // the Reply once nothing can throw any more.
  void (*handle)(Session& session, ServerCore& core, const nlohmann::json& params, Reply& reply);
};

// The entry of a method this build answers, or null.
const MethodEntry* find_method_entry(protocol::Method method);
void dispatch(Session& session, protocol::Request&& request, Reply reply);
// Names of the methods this build answers, in the order of docs/protocol.md "Methods".
std::vector<std::string> available_methods();
// Compares without an early exit, so the time taken does not tell how much of a guess was right.
bool constant_time_equal(const std::string& a, const std::string& b);

}  // namespace twomr::server
