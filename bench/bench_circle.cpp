// One robot, the paper's circle experiment (docs/model.md "Experiments"): torque drive, wheel torques
// [0, 1, 1] N m, 2 s of sim time, sampled every 0.01 s, with the default solver settings (CVODE
// BDF, rtol 1e-6, atol 1e-9, analytic Jacobian).
//
//   BM_CircleSimulation           a new Simulation (bond graph, trajectory recorded) each run, as a
//                                 batch of scenarios or the server runs them: the robot's compiled
//                                 plan is retained from the run before (make_robot_model's cache),
//                                 as SciPy's right-hand side is defined once, outside its timed solves
//   BM_CircleSimulationCold       the same with the retained plans released before each run, so that
//                                 the plan is compiled anew (the first simulation of a robot)
//   BM_CircleIntegrator/<model>   the Integrator alone, samples from dense output (interpolate_to)
//   BM_CircleIntegratorFD/<model> the same with CVODE's difference-quotient Jacobian
//   BM_CircleIntegratorSampleStops/<model>  a solver stop at every sample (advance_to k * 0.01 s):
//                                 how twomr sampled before dense output, for the comparison
//   BM_CircleIntegratorNoSampleStops/bond_graph  one advance to 2 s, no samples at all
//
// Counters are per run: steps, rhs and Jacobian evaluations; the real-time factor is 2 s divided by
// the time of one run (scripts/bench-sim.sh computes it from the medians).
// --final prints the final observation of each model's Simulation as JSON (to compare with the
// SciPy baseline).
// --count=N runs N bond-graph circle Simulations in circles_for_count() (after one run outside it,
// which compiles the plan), for
//   valgrind --tool=callgrind --toggle-collect='*circles_for_count*' bench_circle --count=N
// --count-cold=N does the same with the retained plans released before each run, as
// BM_CircleSimulationCold.
// (instructions per circle: reproducible on a shared machine, unlike seconds).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "bench_support.hpp"
#include "twomr/scenario/simulation.hpp"

namespace {

using twomr::sim::ModelKind;
namespace tb = twomr::bench;

void report(benchmark::State& state, const twomr::sim::IntegratorStats& stats) {
  state.counters["steps"] = static_cast<double>(stats.steps);
  state.counters["rhs_evals"] = static_cast<double>(stats.rhs_evals);
  state.counters["jac_evals"] = static_cast<double>(stats.jacobian_evals);
  state.counters["sim_s"] = tb::kCircleDuration_s;
}

enum class Sampling { dense, stops, none };

void run_integrator(benchmark::State& state, ModelKind kind, bool analytic_jacobian, Sampling sampling) {
  auto model = tb::circle_model(kind);
  twomr::sim::SolverOptions options;
  options.analytic_jacobian = analytic_jacobian;
  twomr::sim::IntegratorStats stats;
  constexpr double kNoStop = std::numeric_limits<double>::infinity();
  for (auto _ : state) {
    const std::vector<double> x0 = model->initial_state({0, 0, 0});
    twomr::sim::Integrator integrator(*model, 0.0, x0, options, twomr::sim::robot_cvode_kernels());
    if (sampling == Sampling::none) {
      integrator.advance_to(tb::kCircleDuration_s);
    } else {
      // Sample times k * sample_dt, exactly as Simulation computes them.
      for (int k = 1; k <= tb::kCircleSamples; ++k) {
        const double t = k * tb::kCircleSampleDt_s;
        if (sampling == Sampling::stops) {
          integrator.advance_to(t);
        } else {
          // The first-output hint is the next sample after t(), as Simulation passes it (it must
          // lie after t(); CVODE only uses it to size the first step after a restart).
          integrator.interpolate_to(t, kNoStop, t);
        }
      }
    }
    benchmark::DoNotOptimize(integrator.x().data());
    stats = integrator.stats();
  }
  report(state, stats);
}

void BM_CircleIntegrator(benchmark::State& state, ModelKind kind) {
  run_integrator(state, kind, true, Sampling::dense);
}
void BM_CircleIntegratorFD(benchmark::State& state, ModelKind kind) {
  run_integrator(state, kind, false, Sampling::dense);
}
void BM_CircleIntegratorSampleStops(benchmark::State& state, ModelKind kind) {
  run_integrator(state, kind, true, Sampling::stops);
}
void BM_CircleIntegratorNoSampleStops(benchmark::State& state, ModelKind kind) {
  run_integrator(state, kind, true, Sampling::none);
}

twomr::sim::SimulationConfig circle_config() {
  twomr::sim::SimulationConfig config;
  config.name = "circle";
  config.sample_dt_s = tb::kCircleSampleDt_s;
  twomr::sim::RobotSpec robot;
  robot.id = "r1";
  robot.commands.push_back({0.0, tb::kCircleTorque_Nm});
  config.robots.push_back(robot);
  return config;
}

// A new Simulation per run; cold: the retained plans released first, so that the plan of the run
// before is freed and this one compiles its own (part of a cold start, so inside the timing).
void run_simulations(benchmark::State& state, bool cold) {
  const twomr::sim::SimulationConfig config = circle_config();
  twomr::sim::IntegratorStats stats;
  for (auto _ : state) {
    if (cold) twomr::sim::release_retained_models();
    twomr::sim::Simulation sim(config);
    sim.advance_to(tb::kCircleDuration_s);
    benchmark::DoNotOptimize(sim.t());
    stats = sim.stats("r1");
  }
  report(state, stats);
}

void BM_CircleSimulation(benchmark::State& state) { run_simulations(state, false); }
void BM_CircleSimulationCold(benchmark::State& state) { run_simulations(state, true); }

BENCHMARK_CAPTURE(BM_CircleIntegrator, bond_graph, ModelKind::bond_graph)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegrator, newton_euler, ModelKind::newton_euler)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegratorFD, bond_graph, ModelKind::bond_graph)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegratorFD, newton_euler, ModelKind::newton_euler)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegratorSampleStops, bond_graph, ModelKind::bond_graph)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegratorSampleStops, newton_euler, ModelKind::newton_euler)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_CircleIntegratorNoSampleStops, bond_graph, ModelKind::bond_graph)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CircleSimulation)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_CircleSimulationCold)->Unit(benchmark::kMicrosecond);

twomr::sim::SimulationConfig circle_config(ModelKind kind) {
  twomr::sim::SimulationConfig config = circle_config();
  config.robots[0].model = kind;
  return config;
}

int print_final() {
  std::printf("{");
  const char* sep = "";
  for (ModelKind kind : {ModelKind::bond_graph, ModelKind::newton_euler}) {
    twomr::sim::Simulation sim(circle_config(kind));
    sim.advance_to(tb::kCircleDuration_s);
    const twomr::sim::IntegratorStats stats = sim.stats("r1");
    const twomr::sim::RobotObservation o = sim.state("r1").obs;
    std::printf(
        "%s\"%s\": {\"pose\": [%.17g, %.17g, %.17g], \"velocity\": [%.17g, %.17g, %.17g], "
        "\"wheel_speed\": [%.17g, %.17g, %.17g], \"steps\": %lld, \"rhs_evals\": %lld, \"jac_evals\": %lld}",
        sep, twomr::sim::to_string(kind).c_str(), o.pose[0], o.pose[1], o.pose[2], o.velocity[0],
        o.velocity[1], o.velocity[2], o.wheel_speed_rad_s[0], o.wheel_speed_rad_s[1], o.wheel_speed_rad_s[2],
        static_cast<long long>(stats.steps), static_cast<long long>(stats.rhs_evals),
        static_cast<long long>(stats.jacobian_evals));
    sep = ", ";
  }
  std::printf("}\n");
  return 0;
}

__attribute__((noinline)) void circles_for_count(const twomr::sim::SimulationConfig& config, long count,
                                                 bool cold) {
  for (long i = 0; i < count; ++i) {
    if (cold) twomr::sim::release_retained_models();
    twomr::sim::Simulation sim(config);
    sim.advance_to(tb::kCircleDuration_s);
    benchmark::DoNotOptimize(sim.t());
  }
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--final") == 0) return print_final();
    if (std::strncmp(argv[i], "--count=", 8) == 0) {
      twomr::sim::Simulation(circle_config()).advance_to(tb::kCircleDuration_s);
      circles_for_count(circle_config(), std::strtol(argv[i] + 8, nullptr, 10), false);
      return 0;
    }
    if (std::strncmp(argv[i], "--count-cold=", 13) == 0) {
      circles_for_count(circle_config(), std::strtol(argv[i] + 13, nullptr, 10), true);
      return 0;
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
