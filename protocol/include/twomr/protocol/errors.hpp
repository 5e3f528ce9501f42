#pragma once
// JSON-RPC error codes of docs/protocol.md "Errors" and the exception that carries one from a handler to
// the session, which turns it into an error response.
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace twomr::protocol {

enum class ErrorCode : int {
  parse_error = -32700,
  invalid_request = -32600,
  method_not_found = -32601,
  invalid_params = -32602,
  internal_error = -32603,
  unknown_simulation = -32001,
  unknown_robot = -32002,
  solver_failure = -32003,
  unauthorized = -32004,
  busy = -32005,
  limit_exceeded = -32006,
};

// The standard message for a code ("Invalid params", "Unknown simulation", ...).
const char* default_message(ErrorCode code);

class RpcError : public std::runtime_error {
 public:
  // data names the field or limit at fault (a string), or is null / an object for richer errors.
  RpcError(ErrorCode code, const std::string& message, nlohmann::json data = nullptr)
      : std::runtime_error(message), code_(code), data_(std::move(data)) {}
  ErrorCode code() const { return code_; }
  const nlohmann::json& data() const { return data_; }

 private:
  ErrorCode code_;
  nlohmann::json data_;
};

// Shorthands for the common cases; the field is what goes into error.data.
RpcError invalid_params(const std::string& field, const std::string& message);
RpcError limit_exceeded(const std::string& limit, const std::string& message);
RpcError unknown_simulation(const std::string& id);  // -32001, data "sim"
RpcError unknown_robot(const std::string& id);       // -32002, data "robot"

}  // namespace twomr::protocol
