#include "twomr/protocol/bondgraph_requests.hpp"

#include <exception>
#include <string>

#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "twomr/core/json_reader.hpp"
#include "twomr/protocol/errors.hpp"

namespace twomr::protocol {

BondGraphSimulateParams parse_bondgraph_simulate(const nlohmann::json& params, const RequestLimits& limits) {
  BondGraphSimulateParams out;
  try {
    if (!params.is_object()) {
      throw invalid_params("params", "params must be an object (params are passed by name), not " +
                                         sim::describe_json_type(params));
    }
    out.spec = sim::parse_bond_graph_run(params);
  } catch (const sim::InputError& e) {
    throw RpcError(ErrorCode::invalid_params, e.what(), e.field().empty() ? "params" : e.field());
  } catch (const nlohmann::json::exception& e) {
    throw RpcError(ErrorCode::invalid_params, e.what(), "params");
  }
  if (out.spec.duration_s > limits.max_step_s) {
    throw limit_exceeded("max_step_s", "duration " + sim::format_number(out.spec.duration_s) + " s is over the limit of " +
                                           sim::format_number(limits.max_step_s) + " s per request");
  }
  return out;
}

}  // namespace twomr::protocol
