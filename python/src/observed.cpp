#include "observed.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>

namespace twomr::python {
namespace {

// Calls visit(states) at t = 0, at every sample time k * sample_dt up to the duration and at the
// duration itself when it is not a sample time. Returns the simulation's final states.
void walk_samples(sim::Simulation& simulation, double duration_s, sim::ThreadPool* pool,
                  const std::function<void(const std::vector<sim::RobotState>&)>& visit) {
  visit(simulation.states());
  const double dt = simulation.sample_dt();
  // advance_to snaps an end within round-off of a sample to it, as run_scenario's single call
  // does; the loop stops at the last sample before the duration and the last call goes there.
  for (std::int64_t k = 1;; ++k) {
    const double t_k = static_cast<double>(k) * dt;
    if (t_k >= duration_s) break;
    simulation.advance_to(t_k, pool);
    if (simulation.t() >= duration_s) break;  // t_k snapped onto the duration
    visit(simulation.states());
  }
  if (simulation.t() < duration_s) {
    simulation.advance_to(duration_s, pool);
    visit(simulation.states());
  } else {
    visit(simulation.states());
  }
}

void require_duration(const sim::Scenario& scenario) {
  if (!(scenario.duration_s > 0) || !std::isfinite(scenario.duration_s)) {
    throw sim::InputError("duration", "duration must be finite and > 0");
  }
}

}  // namespace

ObservedRun run_observed(const sim::Scenario& scenario, sim::ThreadPool* pool) {
  require_duration(scenario);
  sim::Simulation simulation(scenario.config);
  ObservedRun out;
  out.states.resize(simulation.robot_ids().size());
  double last_t = -1;
  walk_samples(simulation, scenario.duration_s, pool, [&](const std::vector<sim::RobotState>& states) {
    // The trajectory holds the samples (k * sample_dt) and nothing at an end between two of them.
    const double t = states.front().t_s;
    const double k = std::round(t / simulation.sample_dt());
    if (t == last_t || t != k * simulation.sample_dt()) return;
    last_t = t;
    for (std::size_t i = 0; i < states.size(); ++i) {
      const sim::RobotObservation& o = states[i].obs;
      StateColumns& c = out.states[i];
      for (std::size_t w = 0; w < 3; ++w) {
        c.current_A[w].push_back(o.current_A[w]);
        c.slip_m_s[w].push_back(o.slip_m_s[w]);
      }
      c.energy_stored_J.push_back(o.energy.stored_J);
      c.energy_supplied_J.push_back(o.energy.supplied_J);
      c.energy_dissipated_J.push_back(o.energy.dissipated_J);
    }
  });
  out.result.name = simulation.name();
  out.result.t_s = simulation.t();
  out.result.final_states = simulation.states();
  if (scenario.config.record_trajectory) out.result.trajectories = simulation.trajectories();
  return out;
}

std::vector<RunSummary> summarize(sim::Scenario scenario, sim::ThreadPool* pool) {
  require_duration(scenario);
  scenario.config.record_trajectory = false;  // only the running measures are kept
  sim::Simulation simulation(scenario.config);
  std::vector<RunSummary> out(simulation.robot_ids().size());
  bool first = true;
  walk_samples(simulation, scenario.duration_s, pool, [&](const std::vector<sim::RobotState>& states) {
    for (std::size_t i = 0; i < states.size(); ++i) {
      const sim::RobotObservation& o = states[i].obs;
      RunSummary& s = out[i];
      if (!first) s.path_length_m += std::hypot(o.pose[0] - s.pose[0], o.pose[1] - s.pose[1]);
      for (double slip : o.slip_m_s) s.max_slip_m_s = std::max(s.max_slip_m_s, std::abs(slip));
      s.id = states[i].id;
      s.t_s = states[i].t_s;
      s.pose = o.pose;
      s.energy_supplied_J = o.energy.supplied_J;
      s.energy_dissipated_J = o.energy.dissipated_J;
    }
    first = false;
  });
  return out;
}

}  // namespace twomr::python
