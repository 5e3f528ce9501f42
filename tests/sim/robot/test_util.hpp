#pragma once
// What the robot suites share: the tight solver their whole-run tolerance factors are derived for,
// piecewise-constant inputs, a run sampled as a Simulation samples it, and the parameterisation
// over both models and both drives.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"

namespace twomr::sim::test {

constexpr double kSampleDt = 0.01;  // s, as a Simulation's default sample_dt

// The tests' tolerances are multiples of these (see each file's banner).
inline SolverOptions TightSolver() {
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  return options;
}

// An input (torque in N m or voltage in V, per drive) that holds from t_s on.
struct Step {
  double t_s;
  Vec3 value;
};

// Integrates from the integrator's time sample by sample (advance_to(k * kSampleDt), k >= 1),
// stopping exactly at each step's time from steps[next] on to set its input and restart the
// multistep history, and calls on_sample(t, x) at every sample. The inputs of the steps before
// `next` are the caller's to have set.
template <class OnSample>
void RunSampled(RobotModel& robot, Integrator& integrator, const std::vector<Step>& steps, std::size_t next,
                double duration_s, OnSample&& on_sample) {
  const auto samples = static_cast<int>(std::llround(duration_s / kSampleDt));
  for (int k = 1; k <= samples; ++k) {
    const double t = k * kSampleDt;
    while (next < steps.size() && steps[next].t_s <= t) {
      integrator.advance_to(steps[next].t_s);
      robot.set_input(steps[next++].value);
      integrator.reinit();
    }
    integrator.advance_to(t);
    on_sample(t, integrator.x());
  }
}

struct Case {
  ModelKind kind;
  Drive drive;
};

inline std::string CaseName(const testing::TestParamInfo<Case>& info) {
  std::string name = to_string(info.param.kind) + "_" + to_string(info.param.drive);
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

}  // namespace twomr::sim::test
