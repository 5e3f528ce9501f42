#pragma once
// Runs of a scenario that look at every robot's whole state at every sample, not only at the motion
// the simulation records: the columns of Result.trajectories beyond pose, velocity and wheel speed
// (currents, slips, energies), and the running measures of twomr.sweep (path length, maximum
// slip), which would otherwise need the whole trajectory in Python and a loop per sample there.
//
// Each robot runs in a simulation of its own, sample by sample (Simulation::advance_to at each
// k * sample_dt): robots never interact and where a run is cut never changes a bit of it, so the
// samples are those of `twomr-sim run` on the same scenario. Robots are spread over the pool.
#include <array>
#include <string>
#include <vector>

#include "twomr/scenario/simulation.hpp"

namespace twomr::python {

// The per-sample state columns that sim::Trajectory does not keep, one entry per sample.
struct StateColumns {
  std::array<std::vector<double>, 3> current_A, slip_m_s;
  std::vector<double> energy_stored_J, energy_supplied_J, energy_dissipated_J;
};

struct ObservedRun {
  sim::ScenarioResult result;        // as sim::run_scenario gives it
  std::vector<StateColumns> states;  // per robot, in the scenario's order, the same samples
};

// The scenario run to its end, observing every sample (t = 0 included).
ObservedRun run_observed(const sim::Scenario& scenario, sim::ThreadPool* pool);

// What twomr.sweep reports of one robot's run.
struct RunSummary {
  std::string id;
  double t_s = 0;  // the time reached (the duration)
  sim::Pose pose{};
  double path_length_m = 0;        // sum of |(dX, dY)| between consecutive samples and to the end
  double energy_supplied_J = 0;    // at the end
  double energy_dissipated_J = 0;  // at the end
  double max_slip_m_s = 0;         // largest |slip| of any wheel at any sample (t = 0 and the end too)
};

// The scenario run to its end without recording trajectories, keeping only the running measures.
std::vector<RunSummary> summarize(sim::Scenario scenario, sim::ThreadPool* pool);

}  // namespace twomr::python
