// Many robots in one Simulation: 1 to 10,000 robots of mixed commands, 10 s of sim time at
// sample_dt 0.01 s, no trajectory recorded (record_trajectory = false), on 1 and 2 threads.
//
// Robot i is a paper-preset bond-graph robot in torque drive at its own pose, with one of four
// command patterns, all changing at 2.5 s intervals so that every robot re-initialises its solver a
// few times: circle, straight line, spin, and seeded pseudo-random torques in [-1, 1] N m.
//
// Threads: 1 = no pool (the caller integrates every robot); 2 = a ThreadPool with one worker, since
// the caller of parallel_for works on its own job too.
//
// Counters: robot_s_per_s = robots x sim seconds / wall second of the advance (the creation is not
// timed); x_realtime = sim seconds / wall second for the whole batch (>= 1 is real time or better);
// cores_used = process CPU time / wall time of the advance (all threads; below the thread count
// when other processes hold the cores) and robot_s_per_cpu_s = robot-seconds per CPU second, the
// figure that does not depend on how much of the shared machine the run got;
// heap_kB_per_robot = the growth of malloc's bytes in use (mallinfo2) from before the Simulation
// is built to after its run, divided by the robot count: exact, whatever ran before in the process.
// --memory=N builds and runs one batch of N robots in a fresh process and prints the VmRSS growth
// per robot too (RSS is only meaningful in a fresh process: freed heap is kept by malloc and reused).
#include <benchmark/benchmark.h>

#include <malloc.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "bench_support.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace {

namespace ts = twomr::sim;

constexpr double kDuration_s = 10.0;
constexpr double kCommandInterval_s = 2.5;

// A small deterministic generator (splitmix64) so that the batch is the same on every run.
double unit_random(std::uint64_t& seed) {
  std::uint64_t z = (seed += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) / static_cast<double>(1ull << 53) * 2.0 - 1.0;  // [-1, 1)
}

// CPU time of the whole process, every thread (s).
double process_cpu_s() {
  timespec now{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
}

// Bytes malloc has handed out and not had back, mmap'ed blocks included.
double heap_in_use_kB() {
  const struct mallinfo2 info = mallinfo2();
  return static_cast<double>(info.uordblks + info.hblkhd) / 1024.0;
}

ts::SimulationConfig mixed_batch(std::size_t robots) {
  ts::SimulationConfig config;
  config.name = "many-robots";
  config.sample_dt_s = 0.01;
  config.record_trajectory = false;
  std::uint64_t seed = 20170101;
  for (std::size_t i = 0; i < robots; ++i) {
    ts::RobotSpec spec;
    spec.id = "r";
    spec.id += std::to_string(i);
    spec.pose = {static_cast<double>(i % 100), static_cast<double>(i / 100), 0.0};
    for (int k = 0; k * kCommandInterval_s < kDuration_s; ++k) {
      const double t = k * kCommandInterval_s, sign = k % 2 == 0 ? 1.0 : -1.0;
      ts::Vec3 torque{};
      switch (i % 4) {
        case 0: torque = {0.0, sign, sign}; break;              // circle, reversing
        case 1: torque = {0.0, sign, -sign}; break;             // straight line, back and forth
        case 2: torque = {0.5 * sign, 0.5 * sign, 0.5 * sign}; break;  // spin on the spot
        default: torque = {unit_random(seed), unit_random(seed), unit_random(seed)}; break;
      }
      spec.commands.push_back({t, torque});
    }
    config.robots.push_back(std::move(spec));
  }
  return config;
}

// One Simulation of the mixed batch, advanced through the 10 s in one advance_to call (chunks of
// samples per robot), or one sample per call as the server's slices advance a simulation (every
// call integrates every robot to the next sample and ends in a barrier).
void run_batch(benchmark::State& state, bool per_sample) {
  const auto robots = static_cast<std::size_t>(state.range(0));
  const auto threads = static_cast<std::size_t>(state.range(1));
  const ts::SimulationConfig config = mixed_batch(robots);
  std::unique_ptr<ts::ThreadPool> pool;
  if (threads > 1) pool = std::make_unique<ts::ThreadPool>(threads - 1);
  const auto samples = static_cast<int>(std::lround(kDuration_s / config.sample_dt_s));
  double heap_kB_per_robot = 0, wall_s = 0, cpu_s = 0;
  bool measured_memory = false;
  for (auto _ : state) {
    const double heap_before_kB = heap_in_use_kB();
    ts::Simulation sim(config);
    const double cpu_start_s = process_cpu_s();
    const auto start = std::chrono::steady_clock::now();
    if (per_sample) {
      for (int k = 1; k <= samples; ++k) sim.advance_to(k * config.sample_dt_s, pool.get());
    } else {
      sim.advance_to(kDuration_s, pool.get());
    }
    const auto stop = std::chrono::steady_clock::now();
    const double iteration_s = std::chrono::duration<double>(stop - start).count();
    state.SetIterationTime(iteration_s);
    wall_s += iteration_s;
    cpu_s += process_cpu_s() - cpu_start_s;
    if (!measured_memory) {
      heap_kB_per_robot = (heap_in_use_kB() - heap_before_kB) / static_cast<double>(robots);
      measured_memory = true;
    }
    benchmark::DoNotOptimize(sim.t());
  }
  state.counters["robots"] = static_cast<double>(robots);
  state.counters["threads"] = static_cast<double>(threads);
  state.counters["robot_s_per_s"] = benchmark::Counter(static_cast<double>(robots) * kDuration_s,
                                                       benchmark::Counter::kIsIterationInvariantRate);
  state.counters["x_realtime"] = benchmark::Counter(kDuration_s, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["heap_kB_per_robot"] = heap_kB_per_robot;
  state.counters["cores_used"] = cpu_s / wall_s;
  state.counters["robot_s_per_cpu_s"] =
      static_cast<double>(robots) * kDuration_s * static_cast<double>(state.iterations()) / cpu_s;
}

void BM_ManyRobots(benchmark::State& state) { run_batch(state, false); }
void BM_ManyRobotsPerSample(benchmark::State& state) { run_batch(state, true); }

// The same robots as independent one-robot Simulations, each advanced through the whole 10 s in one
// task (spread over the threads): the in-run baseline for what lockstep, robot after robot at
// every sample, costs in cache misses and synchronisation. Not what the server does.
void BM_ManyRobotsRobotMajor(benchmark::State& state) {
  const auto robots = static_cast<std::size_t>(state.range(0));
  const auto threads = static_cast<std::size_t>(state.range(1));
  const ts::SimulationConfig batch = mixed_batch(robots);
  std::unique_ptr<ts::ThreadPool> pool;
  if (threads > 1) pool = std::make_unique<ts::ThreadPool>(threads - 1);
  double wall_s = 0, cpu_s = 0;
  for (auto _ : state) {
    std::vector<std::unique_ptr<ts::Simulation>> sims;
    for (const ts::RobotSpec& spec : batch.robots) {
      ts::SimulationConfig one = batch;
      one.robots = {spec};
      sims.push_back(std::make_unique<ts::Simulation>(std::move(one)));
    }
    const double cpu_start_s = process_cpu_s();
    const auto start = std::chrono::steady_clock::now();
    auto advance = [&](std::size_t i) { sims[i]->advance_to(kDuration_s); };
    if (pool) {
      pool->parallel_for(sims.size(), advance);
    } else {
      for (std::size_t i = 0; i < sims.size(); ++i) advance(i);
    }
    const double iteration_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(iteration_s);
    wall_s += iteration_s;
    cpu_s += process_cpu_s() - cpu_start_s;
  }
  state.counters["robots"] = static_cast<double>(robots);
  state.counters["threads"] = static_cast<double>(threads);
  state.counters["robot_s_per_s"] = benchmark::Counter(static_cast<double>(robots) * kDuration_s,
                                                       benchmark::Counter::kIsIterationInvariantRate);
  state.counters["cores_used"] = cpu_s / wall_s;
  state.counters["robot_s_per_cpu_s"] =
      static_cast<double>(robots) * kDuration_s * static_cast<double>(state.iterations()) / cpu_s;
}

void batch_sizes(benchmark::internal::Benchmark* b) {
  for (int threads : {1, 2}) {
    for (int robots : {1, 10, 100, 1000, 10000}) b->Args({robots, threads});
  }
}

// Large batches run once per repetition: 10,000 robots take about a minute on one core.
BENCHMARK(BM_ManyRobots)->Apply(batch_sizes)->UseManualTime()->Unit(benchmark::kMillisecond)
    ->ArgNames({"robots", "threads"})->MinTime(0.5);
BENCHMARK(BM_ManyRobotsPerSample)->Args({1, 1})->Args({10, 1})->Args({100, 1})->Args({1000, 1})->Args({1000, 2})->Args({10000, 2})->UseManualTime()
    ->Unit(benchmark::kMillisecond)->ArgNames({"robots", "threads"})->MinTime(0.5);
BENCHMARK(BM_ManyRobotsRobotMajor)->Args({1000, 1})->Args({1000, 2})->Args({10000, 2})->UseManualTime()
    ->Unit(benchmark::kMillisecond)->ArgNames({"robots", "threads"})->MinTime(0.5);

int memory_mode(std::size_t robots) {
  const ts::SimulationConfig config = mixed_batch(robots);
  const long rss_before_kB = twomr::bench::resident_kB();
  const double heap_before_kB = heap_in_use_kB();
  ts::Simulation sim(config);
  sim.advance_to(1.0);  // a few re-inits and Jacobians: every lazily allocated buffer exists
  const double n = static_cast<double>(robots);
  std::printf("{\"robots\": %zu, \"rss_kB_per_robot\": %.2f, \"heap_kB_per_robot\": %.2f}\n", robots,
              static_cast<double>(twomr::bench::resident_kB() - rss_before_kB) / n,
              (heap_in_use_kB() - heap_before_kB) / n);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--memory=", 9) == 0) {
      return memory_mode(static_cast<std::size_t>(std::strtoul(argv[i] + 9, nullptr, 10)));
    }
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
