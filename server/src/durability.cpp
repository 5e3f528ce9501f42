#include "durability.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>

#include "core.hpp"
#include "log_file.hpp"
#include "memory_budget.hpp"
#include "on_workers.hpp"
#include "registry.hpp"
#include "sim_actor.hpp"
#include "twomr/core/format.hpp"
#include "twomr/protocol/results.hpp"
#include "twomr/server/rpc_errors.hpp"

namespace twomr::server {

using protocol::ErrorCode;
using protocol::RpcError;
using sim::format_number;

namespace {

constexpr int kProtocolVersion = 1;

Registry::Slot reserve_slot(ServerCore& core) {
  auto slot = core.registry.reserve();
  if (!slot) {
    throw protocol::limit_exceeded("max_simulations", "the server already holds " +
                                                          std::to_string(core.config.limits.max_simulations) +
                                                          " simulations");
  }
  return std::move(*slot);
}

// What a simulation at t holds against the memory budget, counted as sim.step counts it: the
// samples up to t, but never more than the window of latest samples it keeps (SimActor), so that a
// day-old simulation restores as cheaply as an hour-old one.
std::size_t bytes_at(const ServerCore& core, std::size_t robots, double t_s, double sample_dt_s) {
  const double window = static_cast<double>(std::max<std::size_t>(1, core.config.limits.max_samples / std::max<std::size_t>(1, robots)));
  const double samples = std::min(std::floor(t_s / sample_dt_s) + 1, window);
  return estimated_bytes(robots, static_cast<std::size_t>(samples));
}

// A log's simulation as an actor of this server, its log kept and written to the state directory.
std::shared_ptr<SimActor> adopt(ServerCore& core, const std::string& id, sim::Replay replay, sim::SimLog log,
                                MemoryBudget::Charge charge) {
  auto actor = std::make_shared<SimActor>(core, id, std::move(replay.simulation), true, std::move(charge));
  actor->keep_log(std::move(log), nullptr);
  actor->persist_log();
  return actor;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read it: " + std::string(std::strerror(errno)));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

void start_log(SimActor& actor) {
  actor.keep_log(sim::SimLog(actor.simulation(), kProtocolVersion), nullptr);
  actor.persist_log();
}

void create_from_snapshot(ServerCore& core, sim::Snapshot snapshot, const Reply& reply) {
  Registry::Slot slot = reserve_slot(core);
  const sim::SimulationConfig config = snapshot.log.config();
  MemoryBudget::Charge charge =
      core.memory.charge(bytes_at(core, config.robots.size(), snapshot.t_s, config.sample_dt_s),
                         "a simulation of " + std::to_string(config.robots.size()) + " robots from a snapshot");
  on_workers(core, reply, [&core, slot = std::move(slot), charge = std::move(charge),
                           snapshot = std::move(snapshot)](Reply& reply) mutable {
    Registry::Slot place = std::move(slot);
    MemoryBudget::Charge held = std::move(charge);
    const std::string refused = "the snapshot does not reproduce on this server (twomr " + sim::program_version() +
                                "): it was made by another build, or edited; ";
    sim::Replay replay;
    try {
      replay = sim::replay_log(snapshot.log, sim::ReplayFrom::last_checkpoint);
    } catch (const sim::LogError& e) {
      throw protocol::invalid_params("snapshot", refused + "snapshot.log[" + std::to_string(e.line() - 1) + "]: " +
                                                     std::string(e.what()).substr(std::string(e.what()).find(':') + 2));
    } catch (const std::invalid_argument& e) {
      throw protocol::invalid_params("snapshot", refused + e.what());
    }
    const std::string hash = sim::state_hash(*replay.simulation);
    if (replay.simulation->t() != snapshot.t_s || hash != snapshot.state_hash) {
      throw protocol::invalid_params(
          "snapshot", refused + "its log replays to t = " + format_number(replay.simulation->t()) +
                          " s with state hash " + hash + ", the snapshot says t = " + format_number(snapshot.t_s) +
                          " s, " + snapshot.state_hash);
    }
    auto actor = adopt(core, place.id(), std::move(replay), std::move(snapshot.log), std::move(held));
    place.commit(actor);
    reply.result(protocol::sim_created_result(actor->id(), actor->t(), actor->robot_ids()));
  });
}

namespace sim_methods {

void snapshot(SimActor& actor, protocol::SimRefParams, Reply reply) {
  actor.enqueue([&actor, reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    try {
      actor.sync_log();
      sim::SimLog* log = actor.log();
      if (!log) throw RpcError(ErrorCode::internal_error, "simulation " + actor.id() + " keeps no log");
      reply.result(protocol::snapshot_result(log->snapshot(actor.simulation())));
    } catch (...) {
      reply.error(current_rpc_error());
    }
    return true;
  });
}

void fork(SimActor& actor, protocol::SimForkParams params, Reply reply) {
  actor.enqueue([&actor, params = std::move(params), reply = std::move(reply)]() -> bool {
    if (!actor.alive(reply)) return true;
    try {
      actor.sync_log();
      const sim::Simulation& sim = actor.simulation();
      const sim::SimLog* log = actor.log();
      if (!log) throw RpcError(ErrorCode::internal_error, "simulation " + actor.id() + " keeps no log");
      const double now = sim.t();
      const double t = params.t_s.value_or(now);
      if (t > now) {
        throw protocol::invalid_params("t", "t = " + format_number(t) + " s is after the simulation's time now (" +
                                                format_number(now) + " s)");
      }
      if (t < log->earliest_t()) {
        throw protocol::invalid_params("t", "t = " + format_number(t) + " s is before the earliest state the log of " +
                                                actor.id() + " holds (" + format_number(log->earliest_t()) + " s)");
      }
      ServerCore& core = actor.core();
      Registry::Slot slot = reserve_slot(core);
      MemoryBudget::Charge charge = core.memory.charge(bytes_at(core, actor.robot_ids().size(), t, sim.sample_dt()),
                                                       "a fork of " + actor.id());
      // The replay (at most one checkpoint interval of simulated time) runs off the strand: the
      // original goes on meanwhile, from the copy of its log taken here.
      on_workers(core, reply, [&core, copy = *log, t, slot = std::move(slot),
                               charge = std::move(charge)](Reply& reply) mutable {
        Registry::Slot place = std::move(slot);
        MemoryBudget::Charge held = std::move(charge);
        sim::Replay replay = sim::replay_log(copy, sim::ReplayFrom::last_checkpoint, t);
        sim::SimLog forked = copy.prefix(replay.lines_used);
        if (replay.cut) {
          forked.advanced(*replay.simulation, t, false);
          forked.flush(*replay.simulation);
        }
        auto actor = adopt(core, place.id(), std::move(replay), std::move(forked), std::move(held));
        place.commit(actor);
        reply.result(protocol::fork_result(actor->id(), actor->t()));
      });
    } catch (...) {
      reply.error(current_rpc_error());
    }
    return true;
  });
}

}  // namespace sim_methods

std::vector<std::string> restore_state_dir(ServerCore& core) {
  std::vector<std::string> report;
  if (!core.config.state_dir) return report;
  const std::filesystem::path dir(*core.config.state_dir);
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("--state-dir " + dir.string() + ": cannot create it: " + ec.message());
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && name.rfind("sim-", 0) == 0 && entry.path().extension() == ".log") {
      files.push_back(entry.path());
    }
  }
  if (ec) throw std::runtime_error("--state-dir " + dir.string() + ": cannot list it: " + ec.message());
  std::sort(files.begin(), files.end());
  for (const auto& path : files) {
    const std::string file = path.string();
    const std::string id = path.stem().string();
    core.registry.skip_id(id);
    try {
      sim::LogText text = sim::split_log_text(read_file(file));
      if (text.torn_bytes > 0) {
        // The process died while writing this record: it was never acknowledged.
        LogFile(file, false).truncate(text.good_bytes);
        report.push_back(file + ":" + std::to_string(text.lines.size() + 1) + ": dropped a torn last record (" +
                         std::to_string(text.torn_bytes) + " bytes)");
      }
      sim::SimLog log = sim::SimLog::from_lines(std::move(text.lines));
      sim::Replay replay = sim::replay_log(log, sim::ReplayFrom::last_checkpoint);
      auto slot = core.registry.reserve_named(id);
      if (!slot) throw std::runtime_error("no place for it (max_simulations, or the id is taken)");
      const sim::Simulation& sim = *replay.simulation;
      MemoryBudget::Charge charge = core.memory.charge(bytes_at(core, sim.robot_ids().size(), sim.t(), sim.sample_dt()),
                                                       "simulation " + id + " from " + file);
      const double t = sim.t();
      const std::size_t robots = sim.robot_ids().size();
      auto actor = std::make_shared<SimActor>(core, id, std::move(replay.simulation), true, std::move(charge));
      actor->keep_log(std::move(log), std::make_unique<LogFile>(file, false));
      slot->commit(actor);
      report.push_back(file + ": restored " + id + " at t = " + format_number(t) + " s (" + std::to_string(robots) +
                       (robots == 1 ? " robot)" : " robots)"));
    } catch (const sim::LogError& e) {
      report.push_back(file + ":" + std::to_string(e.line()) + ": not restored: " +
                       std::string(e.what()).substr(std::string(e.what()).find(':') + 2));
    } catch (const std::exception& e) {
      report.push_back(file + ": not restored: " + e.what());
    }
  }
  return report;
}

}  // namespace twomr::server
