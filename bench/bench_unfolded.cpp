// The TWOMR drawn as the paper draws it (docs/model.md "Motor": a wheel inertia on each wheel
// shaft and a motor inertia on each motor shaft, WheelInertia::separate) against the folded graph
// robots run, on the paper's circle (torque drive, wheel torques [0, 1, 1] N m, 2 s sampled every
// 0.01 s from dense output, default solver: rtol 1e-6, atol 1e-9, analytic Jacobian):
//
//   BM_Unfolded/folded      the folded graph (J_m + J_w/N^2 by hand), explicit path, CVODE
//   BM_Unfolded/eliminated  the separate graph, wheel inertias eliminated by the compiler, CVODE
//   BM_Unfolded/ida         the separate graph on the DAE path (wheel torques algebraic), IDA
//
// All three integrate with SUNDIALS' stock serial kernels (no fixed-size kernels), so that the
// comparison is of the paths alone. Counters: steps, residual or rhs evaluations, Jacobians, and
// sim_s; time per simulated second is the time of a run over 2 s.
// --count=MODE:N runs N circles of MODE (folded, eliminated, ida) in circles_for_count(), for
//   valgrind --tool=callgrind --toggle-collect='*circles_for_count*' bench_unfolded --count=ida:20
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/ida_integrator.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace {

using namespace twomr::sim;

constexpr double kDuration_s = 2.0;
constexpr double kSampleDt_s = 0.01;
constexpr int kSamples = 200;

enum class Mode { folded, eliminated, ida };

void set_torques(auto& system) {
  const double torque[3] = {0.0, 1.0, 1.0};
  for (int w = 1; w <= 3; ++w) system.set_input(system.input_index("tau" + std::to_string(w)), torque[w - 1]);
}

// One circle; returns its stats and leaves X in *x_out (a use of the result).
IntegratorStats circle(Mode mode, double* x_out) {
  const RobotParams& p = preset("paper");
  SolverOptions options;
  if (mode == Mode::ida) {
    CompileOptions keep;
    keep.eliminate_dependent_storage = false;
    static const auto plan =
        CompiledBondGraph::compile(build_twomr_bond_graph(Drive::torque, p, WheelInertia::separate), keep);
    BondGraphDae dae(plan);
    set_torques(dae);
    IdaIntegrator ida(dae, 0.0, dae.initial_state(), dae.initial_derivative_guess(), options, kDuration_s);
    for (int k = 1; k <= kSamples; ++k) ida.interpolate_to(k * kSampleDt_s, kDuration_s, kDuration_s);
    *x_out = ida.y()[dae.state_index("X")];
    return ida.stats();
  }
  static const auto folded = CompiledBondGraph::compile(build_twomr_bond_graph(Drive::torque, p));
  static const auto separate =
      CompiledBondGraph::compile(build_twomr_bond_graph(Drive::torque, p, WheelInertia::separate));
  CompiledBondGraph graph(mode == Mode::folded ? folded : separate);
  set_torques(graph);
  Integrator integrator(graph, 0.0, graph.initial_state(), options);
  for (int k = 1; k <= kSamples; ++k) integrator.interpolate_to(k * kSampleDt_s, kDuration_s, kDuration_s);
  *x_out = integrator.x()[graph.state_index("X")];
  return integrator.stats();
}

void BM_Unfolded(benchmark::State& state, Mode mode) {
  IntegratorStats stats;
  double x = 0;
  for (auto _ : state) {
    stats = circle(mode, &x);
    benchmark::DoNotOptimize(x);
  }
  state.counters["steps"] = static_cast<double>(stats.steps);
  state.counters["evals"] = static_cast<double>(stats.rhs_evals);
  state.counters["jac_evals"] = static_cast<double>(stats.jacobian_evals);
  state.counters["sim_s"] = kDuration_s;
  state.counters["X_m"] = x;
}
BENCHMARK_CAPTURE(BM_Unfolded, folded, Mode::folded)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Unfolded, eliminated, Mode::eliminated)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Unfolded, ida, Mode::ida)->Unit(benchmark::kMillisecond);

[[gnu::noinline]] double circles_for_count(Mode mode, int count) {
  double sum = 0, x = 0;
  for (int i = 0; i < count; ++i) {
    circle(mode, &x);
    sum += x;
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--count=", 8) != 0) continue;
    const std::string spec = argv[i] + 8;
    const std::size_t colon = spec.find(':');
    const std::string name = spec.substr(0, colon);
    const int count = colon == std::string::npos ? 1 : std::atoi(spec.c_str() + colon + 1);
    const Mode mode = name == "ida" ? Mode::ida : name == "eliminated" ? Mode::eliminated : Mode::folded;
    double x = 0;
    circle(mode, &x);  // compiles the plan outside the counted part
    std::printf("%s x %d: X = %.17g\n", name.c_str(), count, circles_for_count(mode, count) / count);
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
