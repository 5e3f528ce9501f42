#include "handlers.hpp"

#include <chrono>

#include <boost/asio/post.hpp>

#include "core.hpp"
#include "session.hpp"
#include "sim_entry.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

#ifndef TWOMR_VERSION
#define TWOMR_VERSION "0.0.0"
#endif

namespace twomr::server {

namespace asio = boost::asio;
using protocol::ErrorCode;
using protocol::Method;
using protocol::RpcError;

namespace {

// Every method of protocol.md is served; the hook stays for builds that leave one out.
bool method_available(Method) { return true; }

std::shared_ptr<SimEntry> find_simulation(ServerCore& core, const std::string& id) {
  auto entry = core.registry.find(id);
  if (!entry) throw RpcError(ErrorCode::unknown_simulation, "unknown simulation '" + id + "'", "sim");
  return entry;
}

RpcError from_input_error(const sim::InputError& e, const std::string& fallback) {
  return RpcError(ErrorCode::invalid_params, e.what(), e.field().empty() ? fallback : e.field());
}

// Runs fn on the worker pool, answering any exception it lets out.
template <class F>
void on_workers(ServerCore& core, const Reply& reply, F fn) {
  asio::post(core.workers, [reply = Reply(reply), fn = std::move(fn)]() mutable {
    try {
      fn(reply);
    } catch (const RpcError& e) {
      reply.error(e);
    } catch (const sim::InputError& e) {
      reply.error(from_input_error(e, ""));
    } catch (const std::exception& e) {
      reply.error(RpcError(ErrorCode::internal_error, e.what()));
    }
  });
}

protocol::ServerInfo server_info(ServerCore& core) {
  protocol::ServerInfo info;
  info.version = TWOMR_VERSION;
  info.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - core.started).count();
  info.simulations = core.registry.size();
  info.robots = core.registry.robots();
  info.threads = core.worker_threads;
  info.limits.max_message_bytes = core.config.limits.max_message_bytes;
  info.limits.max_simulations = core.config.limits.max_simulations;
  info.limits.max_robots = core.config.limits.max_robots;
  info.limits.max_step_s = core.config.limits.max_step_s;
  info.limits.max_image_px = core.config.limits.max_image_px;
  info.limits.max_connections = core.config.limits.max_connections;
  info.limits.max_samples = core.config.limits.max_samples;
  info.methods = available_methods();
  return info;
}

// The Reply is taken by reference and copied only once nothing can throw any more: an argument
// moved into a by-value parameter would be lost if a sibling argument threw first.
void create_simulation(ServerCore& core, protocol::SimCreateParams params, const Reply& reply) {
  auto id = core.registry.reserve();
  if (!id) {
    throw protocol::limit_exceeded("max_simulations", "the server already holds " +
                                                          std::to_string(core.config.limits.max_simulations) +
                                                          " simulations");
  }
  on_workers(core, reply, [&core, id = *id, config = std::move(params.config)](Reply& reply) mutable {
    std::shared_ptr<SimEntry> entry;
    try {
      entry = std::make_shared<SimEntry>(core, id, std::make_unique<sim::Simulation>(std::move(config)));
    } catch (...) {
      core.registry.release();
      throw;
    }
    core.registry.add(entry);
    reply.result(protocol::sim_created_result(id, entry->t(), entry->robot_ids()));
  });
}

void run_scenario(ServerCore& core, protocol::ScenarioRunParams params, const Reply& reply) {
  std::optional<std::string> kept_id;
  if (params.keep) {
    kept_id = core.registry.reserve();
    if (!kept_id) {
      throw protocol::limit_exceeded("max_simulations", "the server already holds " +
                                                            std::to_string(core.config.limits.max_simulations) +
                                                            " simulations (keep: true needs a slot)");
    }
  }
  on_workers(core, reply, [&core, kept_id, params = std::move(params)](Reply& reply) mutable {
    sim::SimulationConfig config = std::move(params.scenario.config);
    // Nobody will ask for the samples of a scenario that is neither kept nor returned nor drawn.
    config.record_trajectory = params.keep || params.trajectory || params.render.has_value();
    std::shared_ptr<SimEntry> entry;
    try {
      const std::string id = kept_id ? *kept_id : "scenario-" + std::to_string(core.next_subscription.fetch_add(1));
      entry = std::make_shared<SimEntry>(core, id, std::make_unique<sim::Simulation>(std::move(config)));
    } catch (...) {
      if (kept_id) core.registry.release();
      throw;
    }
    const bool trajectory = params.trajectory;
    std::optional<PictureRequest> picture;
    if (params.render) picture = PictureRequest{*params.render, std::nullopt, std::nullopt, entry->name()};
    // The entry is not registered while it runs: nobody else can reach it until it is kept.
    entry->advance_then(
        params.scenario.duration_s,
        [&core, entry, kept_id, trajectory, picture, reply](sim::Simulation& simulation, const RpcError* error) mutable {
          auto owned = std::move(entry);  // the job must not keep its own entry alive
          if (error) {
            if (kept_id) core.registry.release();
            reply.error(*error);
            return;
          }
          try {
            std::vector<sim::Trajectory> trajectories;
            if (trajectory) trajectories = simulation.trajectories();
            std::string png;
            if (picture) png = core.pictures.png(*picture, Pictures::tracks(simulation));
            auto result = protocol::scenario_result(kept_id, simulation.name(), simulation.t(), simulation.states(),
                                                    trajectory ? &trajectories : nullptr, picture ? &png : nullptr);
            if (kept_id) core.registry.add(owned);
            reply.result(result);
          } catch (const RpcError& e) {
            if (kept_id) core.registry.release();
            reply.error(e);
          } catch (const std::exception& e) {
            if (kept_id) core.registry.release();
            reply.error(RpcError(ErrorCode::internal_error, e.what()));
          }
        });
  });
}

void handle(Session& session, ServerCore& core, Method method, protocol::Request& request, Reply& reply) {
  const auto& params = request.params;
  const auto& limits = core.request_limits;
  switch (method) {
    case Method::auth: {
      const auto p = protocol::parse_auth(params);
      if (core.config.token && !constant_time_equal(p.token, *core.config.token)) {
        throw RpcError(ErrorCode::unauthorized, "invalid token", "token");
      }
      session.set_authenticated();
      reply.result(protocol::empty_result());
      return;
    }
    case Method::server_info:
      protocol::parse_no_params(params);
      reply.result(protocol::server_info_result(server_info(core)));
      return;
    case Method::model_presets:
      protocol::parse_no_params(params);
      reply.result(protocol::presets_result());
      return;
    case Method::model_describe: {
      auto p = protocol::parse_model_describe(params);
      on_workers(core, reply, [p = std::move(p)](Reply& reply) {
        reply.result(sim::describe_twomr_bond_graph(p.drive, p.resolved));
      });
      return;
    }
    case Method::sim_create: {
      auto p = protocol::parse_sim_create(params, limits);
      create_simulation(core, std::move(p), reply);
      return;
    }
    case Method::sim_list: {
      protocol::parse_no_params(params);
      std::vector<protocol::SimulationSummary> list;
      for (const auto& entry : core.registry.all()) {
        list.push_back({entry->id(), entry->name(), entry->t(), entry->robot_ids(), entry->running()});
      }
      reply.result(protocol::sim_list_result(list));
      return;
    }
    case Method::sim_destroy: {
      const auto p = protocol::parse_sim_ref(params);
      auto entry = find_simulation(core, p.sim);
      entry->destroy(std::move(reply));
      return;
    }
    case Method::sim_command: {
      auto p = protocol::parse_sim_command(params);
      auto entry = find_simulation(core, p.sim);
      entry->command(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_step: {
      auto p = protocol::parse_sim_step(params, limits);
      auto entry = find_simulation(core, p.sim);
      entry->step(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_run: {
      auto p = protocol::parse_sim_run(params);
      auto entry = find_simulation(core, p.sim);
      entry->run(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_pause: {
      const auto p = protocol::parse_sim_ref(params);
      auto entry = find_simulation(core, p.sim);
      entry->pause(std::move(reply));
      return;
    }
    case Method::sim_state: {
      auto p = protocol::parse_sim_state(params);
      auto entry = find_simulation(core, p.sim);
      entry->state(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_trajectory: {
      auto p = protocol::parse_sim_trajectory(params);
      auto entry = find_simulation(core, p.sim);
      entry->trajectory(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_render: {
      auto p = protocol::parse_sim_render(params, limits);
      auto entry = find_simulation(core, p.sim);
      entry->render(std::move(p), std::move(reply));
      return;
    }
    case Method::sim_subscribe: {
      const auto p = protocol::parse_sim_subscribe(params);
      auto entry = find_simulation(core, p.sim);
      entry->subscribe(p.every_s, std::move(reply));
      return;
    }
    case Method::sim_unsubscribe: {
      const auto p = protocol::parse_sim_unsubscribe(params);
      if (!session.owns_subscription(p.subscription)) {
        throw protocol::invalid_params("subscription", "no subscription '" + p.subscription + "' on this connection");
      }
      if (auto entry = session.take_subscription(p.subscription).lock()) entry->unsubscribe(p.subscription);
      reply.result(protocol::empty_result());
      return;
    }
    case Method::scenario_run: {
      auto p = protocol::parse_scenario_run(params, limits);
      run_scenario(core, std::move(p), reply);
      return;
    }
  }
  throw RpcError(ErrorCode::method_not_found, "unknown method", "method");
}

}  // namespace

std::vector<std::string> available_methods() {
  std::vector<std::string> out;
  for (Method m : protocol::all_methods()) {
    if (method_available(m)) out.emplace_back(protocol::method_name(m));
  }
  return out;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  const std::size_t n = std::max(a.size(), b.size());
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

void dispatch(Session& session, protocol::Request&& request, Reply reply) {
  ServerCore& core = session.core();
  try {
    if (core.config.token && !session.authenticated() && request.method != "auth") {
      throw RpcError(ErrorCode::unauthorized, "unauthorized: call auth with the server's token first", "token");
    }
    const auto method = protocol::find_method(request.method);
    if (!method || !method_available(*method)) {
      throw RpcError(ErrorCode::method_not_found, "unknown method '" + reply.method() + "'", "method");
    }
    handle(session, core, *method, request, reply);
  } catch (const RpcError& e) {
    reply.error(e);
  } catch (const sim::InputError& e) {
    reply.error(from_input_error(e, ""));
  } catch (const std::exception& e) {
    reply.error(RpcError(ErrorCode::internal_error, e.what()));
  }
}

}  // namespace twomr::server
