#pragma once
// Shared set-up for the sim benchmarks: the paper's circle experiment (docs/model.md "Experiments") and a
// state in the middle of it, so that right-hand sides are timed where the friction laws are active
// (non-zero slip on every wheel) rather than at rest.
#include <cstddef>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"

namespace twomr::bench {

inline constexpr sim::Vec3 kCircleTorque_Nm = {0.0, 1.0, 1.0};
inline constexpr double kCircleDuration_s = 2.0;
inline constexpr double kCircleSampleDt_s = 0.01;
inline constexpr int kCircleSamples = 200;  // kCircleDuration_s / kCircleSampleDt_s

inline std::unique_ptr<sim::RobotModel> circle_model(sim::ModelKind kind) {
  auto model = sim::make_robot_model(kind, sim::Drive::torque, sim::RobotParams{});
  model->set_input(kCircleTorque_Nm);
  return model;
}

// The model's own state at sim time t_s of the circle run.
inline std::vector<double> circle_state_at(sim::RobotModel& model, double t_s) {
  const std::vector<double> x0 = model.initial_state({0, 0, 0});
  sim::Integrator integrator(model, 0.0, x0, sim::SolverOptions{}, sim::robot_cvode_kernels());
  const int samples = static_cast<int>(t_s / kCircleSampleDt_s + 0.5);
  for (int k = 1; k <= samples; ++k) integrator.advance_to(k * kCircleSampleDt_s);
  return {integrator.x().begin(), integrator.x().end()};
}

// Resident set size of this process (kB), from /proc/self/status; -1 if unreadable.
inline long resident_kB() {
  std::ifstream status("/proc/self/status");
  std::string key;
  while (status >> key) {
    if (key == "VmRSS:") {
      long kB = -1;
      status >> kB;
      return kB;
    }
    status.ignore(1 << 12, '\n');
  }
  return -1;
}

}  // namespace twomr::bench
