// One right-hand-side (and one Jacobian) evaluation of the TWOMR, torque drive, paper parameters:
// the compiled bond-graph plan against the hand-written Newton-Euler equations (docs/model.md "Equations of motion").
// Both are timed at their own state 1 s into the circle experiment, where every friction law is
// away from zero slip, so neither takes a cheap path.
//
// Timing: Google Benchmark; run with --benchmark_repetitions and random interleaving (see
// scripts/bench-sim.sh), the ratio is taken between medians of the same run.
// Instruction counts (reproducible on a shared machine):
//   valgrind --tool=callgrind --toggle-collect='*evaluate_many*' bench_rhs --count=bond-graph:100000
// counts only the instructions of 100000 calls; divide by the count.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_support.hpp"

namespace {

using twomr::sim::ModelKind;

struct RhsFixture {
  explicit RhsFixture(ModelKind kind)
      : model(twomr::bench::circle_model(kind)),
        x(twomr::bench::circle_state_at(*model, 1.0)),
        xdot(x.size()),
        jac(x.size() * x.size()) {}
  std::unique_ptr<twomr::sim::RobotModel> model;
  std::vector<double> x, xdot, jac;
};

void BM_Rhs(benchmark::State& state, ModelKind kind) {
  RhsFixture f(kind);
  for (auto _ : state) {
    f.model->rhs(1.0, f.x, f.xdot);
    benchmark::DoNotOptimize(f.xdot.data());
    benchmark::ClobberMemory();
  }
  state.counters["states"] = static_cast<double>(f.x.size());
}

void BM_Jacobian(benchmark::State& state, ModelKind kind) {
  RhsFixture f(kind);
  for (auto _ : state) {
    f.model->jacobian(1.0, f.x, f.jac);
    benchmark::DoNotOptimize(f.jac.data());
    benchmark::ClobberMemory();
  }
  state.counters["states"] = static_cast<double>(f.x.size());
}

BENCHMARK_CAPTURE(BM_Rhs, bond_graph, ModelKind::bond_graph);
BENCHMARK_CAPTURE(BM_Rhs, newton_euler, ModelKind::newton_euler);
BENCHMARK_CAPTURE(BM_Jacobian, bond_graph, ModelKind::bond_graph);
BENCHMARK_CAPTURE(BM_Jacobian, newton_euler, ModelKind::newton_euler);

// Kept out of line so that callgrind's --toggle-collect can count exactly these calls.
__attribute__((noinline)) void evaluate_many(RhsFixture& f, long count, bool jacobian) {
  for (long i = 0; i < count; ++i) {
    if (jacobian) {
      f.model->jacobian(1.0, f.x, f.jac);
    } else {
      f.model->rhs(1.0, f.x, f.xdot);
    }
    benchmark::DoNotOptimize(f.xdot.data());
    benchmark::DoNotOptimize(f.jac.data());
  }
}

// --count=KIND:N or --count-jacobian=KIND:N, KIND bond-graph | newton-euler.
int count_mode(const char* spec, bool jacobian) {
  const char* colon = std::strchr(spec, ':');
  if (colon == nullptr) {
    std::fprintf(stderr, "expected KIND:N, got %s\n", spec);
    return 2;
  }
  const ModelKind kind = twomr::sim::parse_model_kind(std::string(spec, colon));
  const long count = std::strtol(colon + 1, nullptr, 10);
  RhsFixture f(kind);
  evaluate_many(f, count, jacobian);
  std::printf("%s %s evaluations: %ld\n", jacobian ? "jacobian" : "rhs", std::string(spec, colon).c_str(), count);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--count=", 8) == 0) return count_mode(argv[i] + 8, false);
    if (std::strncmp(argv[i], "--count-jacobian=", 17) == 0) return count_mode(argv[i] + 17, true);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
