#include "twomr/protocol/errors.hpp"


namespace twomr::protocol {

const char* default_message(ErrorCode code) {
  switch (code) {
    case ErrorCode::parse_error: return "Parse error";
    case ErrorCode::invalid_request: return "Invalid request";
    case ErrorCode::method_not_found: return "Method not found";
    case ErrorCode::invalid_params: return "Invalid params";
    case ErrorCode::internal_error: return "Internal error";
    case ErrorCode::unknown_simulation: return "Unknown simulation";
    case ErrorCode::unknown_robot: return "Unknown robot";
    case ErrorCode::solver_failure: return "Solver failure";
    case ErrorCode::unauthorized: return "Unauthorized";
    case ErrorCode::busy: return "Simulation is running";
    case ErrorCode::limit_exceeded: return "Limit exceeded";
  }
  return "Error";
}

RpcError invalid_params(const std::string& field, const std::string& message) {
  return RpcError(ErrorCode::invalid_params, field.empty() ? message : field + ": " + message, field);
}

RpcError limit_exceeded(const std::string& limit, const std::string& message) {
  return RpcError(ErrorCode::limit_exceeded, message, limit);
}

RpcError unknown_simulation(const std::string& id) {
  return RpcError(ErrorCode::unknown_simulation, "unknown simulation '" + id + "'", "sim");
}

RpcError unknown_robot(const std::string& id) {
  return RpcError(ErrorCode::unknown_robot, "unknown robot '" + id + "'", "robot");
}

}  // namespace twomr::protocol
