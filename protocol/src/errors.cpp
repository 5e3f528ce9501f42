#include "twomr/protocol/errors.hpp"

#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/scenario/simulation.hpp"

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

namespace {

RpcError from_render_error(const render::RenderError& e) {
  switch (e.kind()) {
    case render::RenderErrorKind::invalid_request:
      return RpcError(ErrorCode::invalid_params, e.what(), e.field());
    case render::RenderErrorKind::limit_exceeded:
      return RpcError(ErrorCode::limit_exceeded, e.what(), "max_image_px");
    case render::RenderErrorKind::unknown_robot:
      return RpcError(ErrorCode::unknown_robot, e.what(), e.field());
    case render::RenderErrorKind::backend:
      break;
  }
  return RpcError(ErrorCode::internal_error, std::string("rendering failed: ") + e.what(), e.field());
}

}  // namespace

RpcError to_rpc_error(std::exception_ptr error, const ErrorContext& context) {
  // Most derived first: UnknownRobot and InputError are both std::invalid_argument.
  try {
    std::rethrow_exception(std::move(error));
  } catch (const RpcError& e) {
    return e;
  } catch (const sim::InputError& e) {
    return RpcError(ErrorCode::invalid_params, e.what(),
                    e.field().empty() ? std::string(context.input_field) : e.field());
  } catch (const sim::UnknownRobot& e) {
    return unknown_robot(e.id());
  } catch (const sim::SolverError& e) {
    return RpcError(ErrorCode::solver_failure, e.what(), nlohmann::json{{"t", context.t_s.value_or(e.t_reached_s())}});
  } catch (const render::RenderError& e) {
    return from_render_error(e);
  } catch (const std::exception& e) {
    return RpcError(ErrorCode::internal_error, e.what());
  } catch (...) {
    return RpcError(ErrorCode::internal_error, "unknown error");
  }
}

}  // namespace twomr::protocol
