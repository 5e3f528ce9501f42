#include "method_table.hpp"

#include <array>
#include <chrono>

#include "core.hpp"
#include "creation.hpp"
#include "on_workers.hpp"
#include "registry.hpp"
#include "session.hpp"
#include "sim_actor.hpp"
#include "sim_methods.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"
#include "twomr/server/rpc_errors.hpp"

#ifndef TWOMR_VERSION
#define TWOMR_VERSION "0.0.0"
#endif

namespace twomr::server {

using nlohmann::json;
using protocol::ErrorCode;
using protocol::Method;
using protocol::RequestLimits;
using protocol::RpcError;

namespace {

// ---- Parsers in one shape: params and the server's limits in, typed params out. ----

template <class P, P (*Parse)(const json&)>
P without_limits(const json& params, const RequestLimits&) {
  return Parse(params);
}

// ---- Methods on one simulation: parse, find it, queue the job. Written once. ----

template <class P, P (*Parse)(const json&, const RequestLimits&), void (*Job)(SimActor&, P, Reply)>
void on_simulation(Session&, ServerCore& core, const json& params, Reply& reply) {
  P p = Parse(params, core.request_limits);
  auto actor = core.registry.find(p.sim);
  if (!actor) throw protocol::unknown_simulation(p.sim);
  Job(*actor, std::move(p), std::move(reply));
}

// ---- Methods of the server itself. ----

void auth(Session& session, ServerCore& core, const json& params, Reply& reply) {
  const auto p = protocol::parse_auth(params);
  if (core.config.token && !constant_time_equal(p.token, *core.config.token)) {
    throw RpcError(ErrorCode::unauthorized, "invalid token", "token");
  }
  session.set_authenticated();
  reply.result(protocol::empty_result());
}

void server_info(Session&, ServerCore& core, const json& params, Reply& reply) {
  protocol::parse_no_params(params);
  protocol::ServerInfo info;
  info.version = TWOMR_VERSION;
  info.uptime_s = std::chrono::duration<double>(core.clock->now() - core.started).count();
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
  info.limits.memory_budget_mb = core.config.limits.memory_budget_mb;
  info.methods = core.methods;
  reply.result(protocol::server_info_result(info));
}

void model_presets(Session&, ServerCore&, const json& params, Reply& reply) {
  protocol::parse_no_params(params);
  reply.result(protocol::presets_result());
}

void model_describe(Session&, ServerCore& core, const json& params, Reply& reply) {
  auto p = protocol::parse_model_describe(params);
  on_workers(core, reply, [p = std::move(p)](Reply& reply) {
    reply.result(sim::describe_twomr_bond_graph(p.drive, p.resolved));
  });
}

void sim_create(Session&, ServerCore& core, const json& params, Reply& reply) {
  create_simulation(core, protocol::parse_sim_create(params, core.request_limits), reply);
}

void sim_list(Session&, ServerCore& core, const json& params, Reply& reply) {
  protocol::parse_no_params(params);
  std::vector<protocol::SimulationSummary> list;
  for (const auto& actor : core.registry.all()) {
    list.push_back({actor->id(), actor->name(), actor->t(), actor->robot_ids(), actor->running(), actor->stepping()});
  }
  reply.result(protocol::sim_list_result(list));
}

void sim_unsubscribe(Session& session, ServerCore&, const json& params, Reply& reply) {
  const auto p = protocol::parse_sim_unsubscribe(params);
  if (!session.owns_subscription(p.subscription)) {
    throw protocol::invalid_params("subscription", "no subscription '" + p.subscription + "' on this connection");
  }
  if (auto actor = session.take_subscription(p.subscription).lock()) sim_methods::unsubscribe(*actor, p.subscription);
  reply.result(protocol::empty_result());
}

void scenario_run(Session&, ServerCore& core, const json& params, Reply& reply) {
  run_scenario(core, protocol::parse_scenario_run(params, core.request_limits), reply);
}

using protocol::SimCommandParams;
using protocol::SimRefParams;
using protocol::SimRenderParams;
using protocol::SimRunParams;
using protocol::SimStateParams;
using protocol::SimStepParams;
using protocol::SimSubscribeParams;
using protocol::SimTrajectoryParams;

// In protocol::Method's order, so that a method is its own index (checked below).
constexpr std::array kMethods{
    MethodEntry{Method::auth, &auth},
    MethodEntry{Method::server_info, &server_info},
    MethodEntry{Method::model_presets, &model_presets},
    MethodEntry{Method::model_describe, &model_describe},
    MethodEntry{Method::sim_create, &sim_create},
    MethodEntry{Method::sim_list, &sim_list},
    MethodEntry{Method::sim_destroy,
                &on_simulation<SimRefParams, without_limits<SimRefParams, protocol::parse_sim_ref>, sim_methods::destroy>},
    MethodEntry{Method::sim_command,
                &on_simulation<SimCommandParams, without_limits<SimCommandParams, protocol::parse_sim_command>,
                               sim_methods::command>},
    MethodEntry{Method::sim_step, &on_simulation<SimStepParams, protocol::parse_sim_step, sim_methods::step>},
    MethodEntry{Method::sim_run,
                &on_simulation<SimRunParams, without_limits<SimRunParams, protocol::parse_sim_run>, sim_methods::run>},
    MethodEntry{Method::sim_pause,
                &on_simulation<SimRefParams, without_limits<SimRefParams, protocol::parse_sim_ref>, sim_methods::pause>},
    MethodEntry{Method::sim_state,
                &on_simulation<SimStateParams, without_limits<SimStateParams, protocol::parse_sim_state>,
                               sim_methods::state>},
    MethodEntry{Method::sim_trajectory,
                &on_simulation<SimTrajectoryParams, without_limits<SimTrajectoryParams, protocol::parse_sim_trajectory>,
                               sim_methods::trajectory>},
    MethodEntry{Method::sim_render, &on_simulation<SimRenderParams, protocol::parse_sim_render, sim_methods::render>},
    MethodEntry{Method::sim_subscribe,
                &on_simulation<SimSubscribeParams, without_limits<SimSubscribeParams, protocol::parse_sim_subscribe>,
                               sim_methods::subscribe>},
    MethodEntry{Method::sim_unsubscribe, &sim_unsubscribe},
    MethodEntry{Method::scenario_run, &scenario_run},
};

constexpr bool methods_are_their_own_index() {
  for (std::size_t i = 0; i < kMethods.size(); ++i) {
    if (static_cast<std::size_t>(kMethods[i].method) != i) return false;
  }
  return true;
}
static_assert(methods_are_their_own_index(), "kMethods must list protocol::Method in order");

}  // namespace

const MethodEntry* find_method_entry(Method method) {
  const auto i = static_cast<std::size_t>(method);
  return i < kMethods.size() ? &kMethods[i] : nullptr;
}

std::vector<std::string> available_methods() {
  std::vector<std::string> out;
  for (Method m : protocol::all_methods()) {
    if (find_method_entry(m)) out.emplace_back(protocol::method_name(m));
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
    const MethodEntry* entry = method ? find_method_entry(*method) : nullptr;
    if (!entry) throw RpcError(ErrorCode::method_not_found, "unknown method '" + reply.method() + "'", "method");
    entry->handle(session, core, request.params, reply);
  } catch (...) {
    reply.error(current_rpc_error());
  }
}

}  // namespace twomr::server
