#include "twomr/server/rpc_errors.hpp"

#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server {

using protocol::ErrorCode;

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
    return RpcError(ErrorCode::unknown_robot, e.what(), "robot");  // its message lists the robots there are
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

}  // namespace twomr::server
