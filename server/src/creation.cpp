#include "creation.hpp"

#include <memory>
#include <optional>

#include "core.hpp"
#include "durability.hpp"
#include "memory_budget.hpp"
#include "on_workers.hpp"
#include "pictures.hpp"
#include "registry.hpp"
#include "sim_actor.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/server/rpc_errors.hpp"

namespace twomr::server {

using protocol::RpcError;

namespace {

Registry::Slot reserve_slot(ServerCore& core, const char* why) {
  auto slot = core.registry.reserve();
  if (!slot) {
    throw protocol::limit_exceeded("max_simulations", "the server already holds " +
                                                          std::to_string(core.config.limits.max_simulations) +
                                                          " simulations" + why);
  }
  return std::move(*slot);
}

std::string robots_text(std::size_t n) { return std::to_string(n) + (n == 1 ? " robot" : " robots"); }

}  // namespace

// The Reply is taken by reference and copied only once nothing can throw any more: an argument
// moved into a by-value parameter would be lost if a sibling argument threw first.
void create_simulation(ServerCore& core, protocol::SimCreateParams params, const Reply& reply) {
  if (params.snapshot) return create_from_snapshot(core, std::move(*params.snapshot), reply);
  Registry::Slot slot = reserve_slot(core, "");
  const std::size_t robots = params.config.robots.size();
  const bool records = params.config.record_trajectory;
  MemoryBudget::Charge charge =
      core.memory.charge(estimated_bytes(robots, records ? 1 : 0), "a simulation of " + robots_text(robots));
  on_workers(core, reply, [&core, slot = std::move(slot), charge = std::move(charge), records,
                           config = std::move(params.config)](Reply& reply) mutable {
    // Locals of this call: if building throws, both are given back before the error is answered.
    Registry::Slot place = std::move(slot);
    MemoryBudget::Charge held = std::move(charge);
    auto actor = std::make_shared<SimActor>(core, place.id(), std::make_unique<sim::Simulation>(std::move(config)),
                                            records, std::move(held));
    start_log(*actor);
    place.commit(actor);
    reply.result(protocol::sim_created_result(actor->id(), actor->t(), actor->robot_ids()));
  });
}

void run_scenario(ServerCore& core, protocol::ScenarioRunParams params, const Reply& reply) {
  // Held through the run by its job (a copyable std::function, hence shared); given back when
  // the job ends unless the scenario is kept.
  std::shared_ptr<Registry::Slot> slot;
  if (params.keep) slot = std::make_shared<Registry::Slot>(reserve_slot(core, " (keep: true needs a slot)"));
  sim::SimulationConfig config = std::move(params.scenario.config);
  // Nobody will ask for the samples of a scenario that is neither kept nor returned nor drawn.
  config.record_trajectory = params.keep || params.trajectory || params.render.has_value();
  // What building it takes; the samples the run will record are asked for by its first turn,
  // after the max_samples check, as sim.step does.
  const std::size_t robots = config.robots.size();
  MemoryBudget::Charge charge = core.memory.charge(estimated_bytes(robots, config.record_trajectory ? 1 : 0),
                                                   "a scenario of " + robots_text(robots));
  on_workers(core, reply, [&core, slot, charge = std::move(charge), config = std::move(config),
                           params = std::move(params)](Reply& reply) mutable {
    const bool records = config.record_trajectory;
    std::shared_ptr<Registry::Slot> kept = std::move(slot);
    MemoryBudget::Charge held = std::move(charge);
    const std::string id = kept ? kept->id() : "scenario-" + std::to_string(core.next_subscription.fetch_add(1));
    auto actor = std::make_shared<SimActor>(core, id, std::make_unique<sim::Simulation>(std::move(config)), records,
                                            std::move(held));
    // A kept scenario is a simulation like the others: its log starts at t = 0 and reaches the
    // state directory when it is kept.
    if (kept) actor->keep_log(sim::SimLog(actor->simulation(), 1), nullptr);
    const bool trajectory = params.trajectory;
    std::optional<PictureRequest> picture;
    if (params.render) {
      picture = PictureRequest{*params.render, std::nullopt, std::nullopt, params.render_title.value_or(actor->name())};
    }
    const double t_end_s = params.scenario.duration_s;
    // The actor is not registered while it runs: nobody else can reach it until it is kept.
    actor->enqueue([actor_ptr = actor.get(), t_end_s, checked = false, &core,
                    done_state = std::make_shared<std::pair<std::shared_ptr<SimActor>, std::shared_ptr<Registry::Slot>>>(
                        actor, std::move(kept)),
                    trajectory, picture, reply]() mutable -> bool {
      SimActor& a = *actor_ptr;
      std::optional<RpcError> failure;
      if (!checked) {
        checked = true;
        // The answer's trajectories and picture need every sample, so they must fit in the window.
        failure = a.admit(t_end_s, trajectory || picture.has_value());
      }
      if (!failure) {
        std::optional<RpcError> error;
        if (a.advance_slice(t_end_s, error) == SimActor::Progress::more) return false;
        failure = std::move(error);
      }
      std::optional<nlohmann::json> result;
      {
        // Given back at the end of this block, before the answer, unless the scenario is kept;
        // the job must not keep its own actor alive either.
        auto [owned, kept_slot] = std::move(*done_state);
        if (!failure) {
          try {
            sim::Simulation& simulation = a.simulation();
            std::vector<sim::Trajectory> trajectories;
            if (trajectory) trajectories = simulation.trajectories();
            std::string png;
            if (picture) png = core.pictures.png(*picture, Pictures::scene(simulation));
            std::optional<std::string> kept_id;
            if (kept_slot) kept_id = kept_slot->id();
            result = protocol::scenario_result(kept_id, simulation.name(), simulation.t(), simulation.states(),
                                               trajectory ? &trajectories : nullptr, picture ? &png : nullptr,
                                               simulation.events());
            if (kept_slot) {
              a.persist_log();
              kept_slot->commit(owned);
            }
          } catch (...) {
            failure = current_rpc_error();
          }
        }
      }
      if (failure) {
        reply.error(*failure);
      } else {
        reply.result(*result);
      }
      return true;
    });
  });
}

}  // namespace twomr::server
