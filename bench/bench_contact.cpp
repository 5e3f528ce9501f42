// Contact (docs/model.md "Contact between bodies"), two workloads, each run inside run_case() so
// that callgrind can count its instructions alone:
//
//   sparse-off  50 paper robots on a 3 m grid driving small circles (never closer than 1 m),
//               10 s at sample_dt 0.01 s, no world: today's path
//   sparse-on   the same with a world (an arena far around them): the regrouping at every sample
//               is all that contact adds, since no robot ever comes near another or a wall
//   dense       20 robots packed in a 5 x 4 grid, 1 cm apart, in an arena that holds them tight,
//               each driving its own torques for 2 s: one island of 20 that touches all along
//
//   formation   what forming a contact island costs: a ContactIsland of 2, 5, 10 and 20 bond-graph
//               robots in an arena (4 sides), which compiles its contact bond graph (every pair of
//               members and every member with every side), built 20 times each
//
// Prints CPU seconds per robot-second for the case and, for sparse-on, whether its trajectories are
// bit-identical to sparse-off's; for formation the CPU time per island and the graph's size.
// Instructions:
//   valgrind --tool=callgrind --toggle-collect='*run_case*' bench_contact sparse-off   (and sparse-on, dense)
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/robot/contact.hpp"
#include "twomr/scenario/simulation.hpp"

namespace {

namespace ts = twomr::sim;

double cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

ts::SimulationConfig sparse(bool with_world) {
  ts::SimulationConfig config;
  for (int i = 0; i < 50; ++i) {
    ts::RobotSpec robot;
    robot.id = std::string("r").append(std::to_string(i));
    robot.pose = {3.0 * (i % 10), 3.0 * (i / 10), 0.1 * i};
    const double a = 0.2 + 0.01 * (i % 7);
    robot.commands.push_back({0.0, {0.0, a, a}});
    robot.commands.push_back({5.0, {0.0, -a, -a}});
    config.robots.push_back(robot);
  }
  if (with_world) {
    ts::World world;
    world.arena = std::array<double, 4>{-50, -50, 80, 70};
    config.world = world;
  }
  config.record_trajectory = true;
  return config;
}

ts::SimulationConfig dense() {
  ts::SimulationConfig config;
  std::uint64_t seed = 7;
  auto unit = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(seed >> 11) / 9007199254740992.0 * 2 - 1;
  };
  for (int i = 0; i < 20; ++i) {
    ts::RobotSpec robot;
    robot.id = std::string("r").append(std::to_string(i));
    robot.pose = {0.21 * (i % 5) - 0.42, 0.21 * (i / 5) - 0.315, 0.0};
    robot.commands.push_back({0.0, {unit(), unit(), unit()}});
    robot.commands.push_back({1.0, {unit(), unit(), unit()}});
    config.robots.push_back(robot);
  }
  ts::World world;
  world.arena = std::array<double, 4>{-0.535, -0.43, 0.535, 0.43};
  config.world = world;
  return config;
}

__attribute__((noinline)) std::unique_ptr<ts::Simulation> run_case(const ts::SimulationConfig& config,
                                                                     double duration_s) {
  auto sim = std::make_unique<ts::Simulation>(config);
  sim->advance_to(duration_s);
  return sim;
}

}  // namespace

void formation() {
  ts::World world;
  world.arena = std::array<double, 4>{-5, -5, 5, 5};
  for (std::size_t members : {2, 5, 10, 20}) {
    std::vector<std::unique_ptr<ts::RobotModel>> robots;
    std::vector<ts::RobotModel*> pointers;
    for (std::size_t i = 0; i < members; ++i) {
      robots.push_back(ts::make_robot_model(ts::ModelKind::bond_graph, ts::Drive::torque, ts::RobotParams{}));
      pointers.push_back(robots.back().get());
    }
    constexpr int kRepeats = 20;
    std::size_t elements = 0, states = 0;
    const double t0 = cpu_s();
    for (int k = 0; k < kRepeats; ++k) {
      const ts::ContactIsland island(world, pointers);
      elements = island.contact_bond_graph()->graph().elements().size();
      states = island.state_size();
    }
    const double per_island = (cpu_s() - t0) / kRepeats;
    std::printf("formation: %zu members, contact graph of %zu elements, island of %zu states: %.3g CPU ms\n", members,
                elements, states, 1e3 * per_island);
  }
}

int main(int argc, char** argv) {
  const std::string which = argc > 1 ? argv[1] : "";
  if (which == "formation") {
    formation();
    return 0;
  }
  if (which != "sparse-off" && which != "sparse-on" && which != "dense") {
    std::fprintf(stderr, "usage: bench_contact sparse-off | sparse-on | dense | formation\n");
    return 2;
  }
  const ts::SimulationConfig config = which == "dense" ? dense() : sparse(which == "sparse-on");
  const double duration_s = which == "dense" ? 2.0 : 10.0;
  const double t0 = cpu_s();
  const std::unique_ptr<ts::Simulation> sim = run_case(config, duration_s);
  const double cpu = cpu_s() - t0;
  const double robot_s = duration_s * static_cast<double>(config.robots.size());
  std::printf("%s: %zu robots x %g s, %.3f CPU s, %.3g CPU s per robot-second\n", which.c_str(), config.robots.size(),
              duration_s, cpu, cpu / robot_s);
  if (which == "sparse-on") {
    const std::unique_ptr<ts::Simulation> plain = run_case(sparse(false), duration_s);
    bool same = true;
    for (const std::string& id : sim->robot_ids()) {
      const ts::Trajectory a = sim->trajectory(id), b = plain->trajectory(id);
      same = same && a.x_m == b.x_m && a.y_m == b.y_m && a.theta_rad == b.theta_rad && a.vx_m_s == b.vx_m_s;
    }
    std::printf("sparse-on trajectories bit-identical to sparse-off: %s\n", same ? "yes" : "NO");
  }
  if (which == "dense") {
    std::size_t contacts = 0;
    for (const ts::SimEvent& e : sim->events()) contacts += e.event == "contact" ? 1 : 0;
    std::printf("dense: %zu contact events\n", contacts);
  }
  return 0;
}
