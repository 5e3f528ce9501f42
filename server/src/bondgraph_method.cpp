#include "bondgraph_method.hpp"

#include <optional>
#include <string>
#include <utility>

#include "core.hpp"
#include "memory_budget.hpp"
#include "on_workers.hpp"
#include "twomr/core/format.hpp"
#include "twomr/protocol/bondgraph_requests.hpp"
#include "twomr/protocol/errors.hpp"
#include "twomr/scenario/bond_graph_run.hpp"

namespace twomr::server {

namespace {

// What a run holds while it goes: its model and integrator (about a robot's), and its samples:
// the time, every output and the four energy columns.
std::size_t run_bytes(std::size_t samples, std::size_t outputs) {
  return kBytesPerRobot + samples * (outputs + 5) * sizeof(double);
}

}  // namespace

void bondgraph_simulate(Session&, ServerCore& core, const nlohmann::json& params, Reply& reply) {
  protocol::BondGraphSimulateParams p = protocol::parse_bondgraph_simulate(params, core.request_limits);
  // The model first, before anything is built, as for sim.create; the samples once they are known.
  MemoryBudget::Charge charge = core.memory.charge(run_bytes(0, 0), "a bond-graph run");
  on_workers(core, reply, [&core, charge = std::move(charge), spec = std::move(p.spec)](Reply& reply) mutable {
    MemoryBudget::Charge held = std::move(charge);
    const std::string name = spec.graph.name();
    sim::BondGraphRun run(std::move(spec));
    const std::size_t samples = run.sample_count();
    if (samples > core.config.limits.max_samples) {
      throw protocol::limit_exceeded("max_samples", "the run would record " + std::to_string(samples) +
                                                        " samples; the limit per simulation is " +
                                                        std::to_string(core.config.limits.max_samples));
    }
    held.grow_to(run_bytes(samples, run.output_count()),
                 "bond graph '" + name + "' (" + std::to_string(samples) + " samples of " +
                     std::to_string(run.output_count()) + " outputs)");
    reply.result(sim::to_json(run.run()));
  });
}

}  // namespace twomr::server
