#include "observed.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <iterator>
#include <optional>

#include "twomr/scenario/thread_pool.hpp"

namespace twomr::python {
namespace {

void require_duration(const sim::Scenario& scenario) {
  if (!(scenario.duration_s > 0) || !std::isfinite(scenario.duration_s)) {
    throw sim::InputError("duration", "duration must be finite and > 0");
  }
}

// Calls visit(m, state, is_sample) for every robot ids[m] at t = 0, at every sample time
// k * sample_dt before the duration, and at the duration (is_sample when that is a sample time too).
template <class Visit>
void walk_samples(sim::Simulation& simulation, const std::vector<std::string>& ids, double duration_s, Visit&& visit) {
  auto visit_all = [&](bool is_sample) {
    for (std::size_t m = 0; m < ids.size(); ++m) visit(m, simulation.state(ids[m]), is_sample);
  };
  visit_all(true);
  const double dt = simulation.sample_dt();
  for (std::int64_t k = 1;; ++k) {
    const double t_k = static_cast<double>(k) * dt;
    if (t_k >= duration_s) break;
    simulation.advance_to(t_k);
    visit_all(true);
    if (simulation.t() >= duration_s) return;
  }
  const double before = simulation.t();
  simulation.advance_to(duration_s);
  if (simulation.t() == before) return;  // the duration snapped onto the sample just visited
  const double t = simulation.t();
  visit_all(t == std::round(t / dt) * dt);
}

// Without a world the robots of a simulation move on their own (nothing couples them), so a robot
// run alone in a simulation of its own gives its bits, and its events; robot after robot keeps each
// one's data in the cache while the run is cut at every sample. With a world they may touch, so
// they run together, as one group. The whole config is checked first, so that errors name the
// robot's place in the scenario. A solver failure is the one a simulation of all the robots would
// report: the first in sim time (the lowest index among equals), with the time every robot would be
// back at. per_group(members, simulation) gets the robots' indices in the scenario.
template <class PerGroup>
void for_each_group(const sim::Scenario& scenario, sim::ThreadPool* pool, PerGroup&& per_group) {
  require_duration(scenario);
  { const sim::Simulation check(scenario.config); }
  const std::size_t n = scenario.config.robots.size();
  if (scenario.config.world) {
    std::vector<std::size_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = i;
    sim::Simulation simulation(scenario.config);
    per_group(all, simulation);
    return;
  }
  std::vector<std::exception_ptr> errors(n);
  std::vector<double> reached(n, 0.0);
  auto task = [&](std::size_t i) {
    sim::SimulationConfig alone = scenario.config;
    alone.robots = {scenario.config.robots[i]};
    try {
      sim::Simulation simulation(std::move(alone));
      per_group(std::vector<std::size_t>{i}, simulation);
    } catch (const sim::SolverError& e) {
      errors[i] = std::current_exception();
      reached[i] = e.t_reached_s();
    } catch (...) {
      errors[i] = std::current_exception();
      reached[i] = -1;  // not a solver failure: reported first
    }
  };
  if (pool != nullptr && n > 1) {
    pool->parallel_for(n, task);
  } else {
    for (std::size_t i = 0; i < n; ++i) task(i);
  }
  std::optional<std::size_t> first;
  for (std::size_t i = 0; i < n; ++i) {
    if (errors[i] && (!first || reached[i] < reached[*first])) first = i;
  }
  if (first) std::rethrow_exception(errors[*first]);
}

std::vector<std::string> ids_of(const sim::Scenario& scenario, const std::vector<std::size_t>& members) {
  std::vector<std::string> ids;
  for (std::size_t i : members) ids.push_back(scenario.config.robots[i].id);
  return ids;
}

}  // namespace

ObservedRun run_observed(const sim::Scenario& scenario, sim::ThreadPool* pool) {
  const std::size_t n = scenario.config.robots.size();
  ObservedRun out;
  out.states.resize(n);
  out.result.trajectories.resize(n);
  out.result.final_states.resize(n);
  std::vector<double> end(n, 0.0);
  std::vector<std::vector<sim::SimEvent>> events(n);
  for_each_group(scenario, pool, [&](const std::vector<std::size_t>& members, sim::Simulation& simulation) {
    const std::vector<std::string> ids = ids_of(scenario, members);
    walk_samples(simulation, ids, scenario.duration_s, [&](std::size_t m, const sim::RobotState& state, bool is_sample) {
      if (!is_sample) return;  // the trajectory holds samples only
      StateColumns& c = out.states[members[m]];
      const sim::RobotObservation& o = state.obs;
      for (std::size_t w = 0; w < 3; ++w) {
        c.current_A[w].push_back(o.current_A[w]);
        c.slip_m_s[w].push_back(o.slip_m_s[w]);
      }
      c.energy_stored_J.push_back(o.energy.stored_J);
      c.energy_supplied_J.push_back(o.energy.supplied_J);
      c.energy_dissipated_J.push_back(o.energy.dissipated_J);
    });
    for (std::size_t m = 0; m < members.size(); ++m) {
      const std::size_t i = members[m];
      out.result.final_states[i] = simulation.state(ids[m]);
      if (scenario.config.record_trajectory) out.result.trajectories[i] = simulation.trajectory(ids[m]);
      end[i] = simulation.t();
    }
    // A group's events are in the simulation's order already: they go with its first robot.
    events[members.front()] = simulation.events();
  });
  // The simulation's order: by time, equal times in robot order, then in the order found.
  for (std::vector<sim::SimEvent>& robot_events : events) {
    out.result.events.insert(out.result.events.end(), std::make_move_iterator(robot_events.begin()),
                             std::make_move_iterator(robot_events.end()));
  }
  std::stable_sort(out.result.events.begin(), out.result.events.end(),
                   [](const sim::SimEvent& a, const sim::SimEvent& b) { return a.t_s < b.t_s; });
  out.result.name = scenario.config.name;
  out.result.t_s = n > 0 ? end.front() : 0.0;
  if (!scenario.config.record_trajectory) out.result.trajectories.clear();
  return out;
}

std::vector<RunSummary> summarize(sim::Scenario scenario, sim::ThreadPool* pool) {
  scenario.config.record_trajectory = false;  // only the running measures are kept
  std::vector<RunSummary> out(scenario.config.robots.size());
  std::vector<char> first(out.size(), 1);
  for_each_group(scenario, pool, [&](const std::vector<std::size_t>& members, sim::Simulation& simulation) {
    walk_samples(simulation, ids_of(scenario, members), scenario.duration_s,
                 [&](std::size_t m, const sim::RobotState& state, bool) {
                   RunSummary& s = out[members[m]];
                   const sim::RobotObservation& o = state.obs;
                   if (!first[members[m]]) s.path_length_m += std::hypot(o.pose[0] - s.pose[0], o.pose[1] - s.pose[1]);
                   first[members[m]] = 0;
                   for (double slip : o.slip_m_s) s.max_slip_m_s = std::max(s.max_slip_m_s, std::abs(slip));
                   s.id = state.id;
                   s.t_s = state.t_s;
                   s.pose = o.pose;
                   s.energy_supplied_J = o.energy.supplied_J;
                   s.energy_dissipated_J = o.energy.dissipated_J;
                 });
  });
  return out;
}

}  // namespace twomr::python
