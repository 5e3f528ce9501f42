#pragma once
// The one mapping from exceptions to JSON-RPC errors. It lives in the server, the only place that
// answers with them, because it is the one layer that sees every kind of exception: the
// simulation's (through protocol) and the renderer's.
#include <exception>
#include <optional>
#include <string_view>

#include "twomr/protocol/errors.hpp"

namespace twomr::server {

using protocol::RpcError;

// What an exception alone does not tell: the field to blame when an input error names none, and
// the simulation time a solver failure is reported at.
struct ErrorContext {
  std::string_view input_field;  // for a sim::InputError whose field() is empty
  std::optional<double> t_s;     // data {"t": t_s} of a solver failure (default: the time it reached)
};

// The one mapping from exceptions to JSON-RPC errors (docs/protocol.md "Errors"):
//   RpcError                      -> itself
//   sim::InputError               -> -32602, data = its field (or context.input_field)
//   sim::UnknownRobot             -> -32002 with its message (the robots there are), data "robot"
//   sim::SolverError              -> -32003 with its message, data {"t": ...}
//   render::RenderError           -> by kind: -32602 / -32006 (data "max_image_px") / -32002, data
//                                    = its field; backend failures -32603 "rendering failed: ..."
//   any other std::exception      -> -32603 with its message
//   anything else                 -> -32603 "unknown error"
RpcError to_rpc_error(std::exception_ptr error, const ErrorContext& context = {});
// The same for the exception being handled: call it inside a catch block.
inline RpcError current_rpc_error(const ErrorContext& context = {}) {
  return to_rpc_error(std::current_exception(), context);
}

}  // namespace twomr::server
