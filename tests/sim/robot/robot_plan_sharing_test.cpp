// Robots that share one immutable compiled plan (make_robot_model's cache, CompiledBondGraph on a
// shared Plan) behave exactly as robots with a plan of their own: bit for bit the same right-hand
// sides, Jacobians, observations and integrated runs, each with its own inputs and workspace, and
// created safely from several threads at once.
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

// Bitwise equality (so that -0.0 != 0.0 and NaN == NaN of the same payload).
::testing::AssertionResult SameBits(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "sizes " << a.size() << " vs " << b.size();
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a[i]) != std::bit_cast<std::uint64_t>(b[i])) {
      return ::testing::AssertionFailure() << "entry " << i << ": " << a[i] << " vs " << b[i];
    }
  }
  return ::testing::AssertionSuccess();
}

std::vector<double> Flatten(const RobotObservation& o) {
  std::vector<double> v;
  for (const auto* a : {&o.pose, &o.velocity, &o.wheel_speed_rad_s, &o.current_A, &o.slip_m_s}) {
    v.insert(v.end(), a->begin(), a->end());
  }
  v.insert(v.end(), {o.energy.stored_J, o.energy.supplied_J, o.energy.dissipated_J, o.supplied_power_W,
                     o.dissipated_power_W});
  return v;
}

std::vector<double> RandomState(std::mt19937& rng, std::size_t n) {
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<double> x(n);
  for (double& v : x) v = u(rng);
  return x;
}

// rhs, Jacobian and observation of a model at (t, x), in one vector.
std::vector<double> Evaluate(RobotModel& model, double t, const std::vector<double>& x) {
  const std::size_t n = model.state_size();
  std::vector<double> xdot(n), jac(n * n);
  model.rhs(t, x, xdot);
  model.jacobian(t, x, jac);
  std::vector<double> all = xdot;
  all.insert(all.end(), jac.begin(), jac.end());
  const std::vector<double> observed = Flatten(model.observe(t, x));
  all.insert(all.end(), observed.begin(), observed.end());
  return all;
}

// The circle experiment (docs/model.md "Experiments"), integrated sample by sample.
std::vector<double> CircleRun(RobotModel& model) {
  model.set_input({0.0, 1.0, 1.0});
  Integrator integrator(model, 0.0, model.initial_state({0.1, -0.2, 0.3}), SolverOptions{});
  for (int k = 1; k <= 100; ++k) integrator.advance_to(k * 0.01);
  return {integrator.x().begin(), integrator.x().end()};
}

class SharedPlan : public ::testing::TestWithParam<Drive> {};

TEST_P(SharedPlan, RobotsWithTheSameParametersShareOnePlan) {
  const Drive drive = GetParam();
  RobotParams p;
  p.m = 8.25;  // not used by other tests, so the plan is this test's own
  auto a = make_robot_model(ModelKind::bond_graph, drive, p);
  auto b = make_robot_model(ModelKind::bond_graph, drive, p);
  ASSERT_NE(shared_plan_of(*a), nullptr);
  EXPECT_EQ(shared_plan_of(*a), shared_plan_of(*b));

  // Any difference in the key gives another plan: the drive, a parameter by one ulp, the sign of a
  // zero.
  auto other_drive = make_robot_model(ModelKind::bond_graph, drive == Drive::torque ? Drive::voltage : Drive::torque, p);
  EXPECT_NE(shared_plan_of(*other_drive), shared_plan_of(*a));
  RobotParams ulp = p;
  ulp.m = std::nextafter(p.m, 10.0);
  EXPECT_NE(shared_plan_of(*make_robot_model(ModelKind::bond_graph, drive, ulp)), shared_plan_of(*a));
  RobotParams plus_zero = p, minus_zero = p;
  plus_zero.beta_x = 0.0;
  minus_zero.beta_x = -0.0;
  auto pz = make_robot_model(ModelKind::bond_graph, drive, plus_zero);
  auto mz = make_robot_model(ModelKind::bond_graph, drive, minus_zero);
  EXPECT_NE(shared_plan_of(*pz), shared_plan_of(*mz));

  // make_bond_graph_robot(drive, params) compiles a plan of its own; Newton-Euler has none.
  EXPECT_NE(shared_plan_of(*make_bond_graph_robot(drive, p)), shared_plan_of(*a));
  EXPECT_EQ(shared_plan_of(*make_robot_model(ModelKind::newton_euler, drive, p)), nullptr);
}

TEST_P(SharedPlan, APlanLivesAsLongAsARobotRunsIt) {
  const Drive drive = GetParam();
  RobotParams p;
  p.Iz = 0.1875;  // this test's own plan
  const std::size_t before = shared_model_count();
  auto a = make_robot_model(ModelKind::bond_graph, drive, p);
  EXPECT_EQ(shared_model_count(), before + 1);
  auto b = make_robot_model(ModelKind::bond_graph, drive, p);
  EXPECT_EQ(shared_model_count(), before + 1);
  a.reset();
  EXPECT_EQ(shared_model_count(), before + 1) << "b still runs the plan";
  b.reset();
  EXPECT_EQ(shared_model_count(), before);
}

TEST_P(SharedPlan, TheNextRobotOfTheSameParametersReusesARetainedPlan) {
  const Drive drive = GetParam();
  RobotParams p;
  p.Iz = 0.1975;  // this test's own plan
  const std::size_t before = shared_model_count();
  auto a = make_robot_model(ModelKind::bond_graph, drive, p);
  const BondGraphRobotPlan* plan = shared_plan_of(*a);
  const std::vector<double> run_a = CircleRun(*a);
  a.reset();
  EXPECT_EQ(shared_model_count(), before) << "no robot runs the plan";
  EXPECT_GE(retained_model_count(), 1u);
  // The plan is still alive (retained), so no new plan can have its address: equal means reused.
  auto b = make_robot_model(ModelKind::bond_graph, drive, p);
  EXPECT_EQ(shared_plan_of(*b), plan);
  EXPECT_EQ(shared_model_count(), before + 1);
  EXPECT_TRUE(SameBits(CircleRun(*b), run_a)) << "a reused plan integrates as the one it was";
}

TEST_P(SharedPlan, AtMostEightPlansAreRetainedAndTheyCanBeReleased) {
  const Drive drive = GetParam();
  const std::size_t before = shared_model_count();
  for (int k = 0; k < 12; ++k) {
    RobotParams p;
    p.Iz = 0.2 + 0.001 * k;  // twelve distinct plans, each robot gone before the next is made
    auto robot = make_robot_model(ModelKind::bond_graph, drive, p);
    EXPECT_EQ(shared_model_count(), before + 1);
  }
  EXPECT_EQ(retained_model_count(), 8u);
  EXPECT_EQ(shared_model_count(), before);
  RobotParams kept;
  kept.Iz = 0.25;
  auto running = make_robot_model(ModelKind::bond_graph, drive, kept);
  release_retained_models();
  EXPECT_EQ(retained_model_count(), 0u);
  EXPECT_EQ(shared_model_count(), before + 1) << "a plan that a robot runs is not released";
  auto second = make_robot_model(ModelKind::bond_graph, drive, kept);
  EXPECT_EQ(shared_plan_of(*second), shared_plan_of(*running)) << "and it is still shared";
}

TEST_P(SharedPlan, SharedRobotsHaveIndependentInputsAndWorkspaces) {
  const Drive drive = GetParam();
  const RobotParams p = preset("paper");
  auto a = make_robot_model(ModelKind::bond_graph, drive, p);
  auto b = make_robot_model(ModelKind::bond_graph, drive, p);
  ASSERT_EQ(shared_plan_of(*a), shared_plan_of(*b));
  auto a_alone = make_bond_graph_robot(drive, p);
  auto b_alone = make_bond_graph_robot(drive, p);
  const Vec3 input_a = {0.3, -0.7, 1.1}, input_b = {-1.0, 0.25, 0.0};
  a->set_input(input_a);
  b->set_input(input_b);
  a_alone->set_input(input_a);
  b_alone->set_input(input_b);
  EXPECT_EQ(a->input(), input_a);
  EXPECT_EQ(b->input(), input_b);

  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<double> xa = RandomState(rng, a->state_size()), xb = RandomState(rng, b->state_size());
    // Interleaved: a's evaluation leaves its values in a's workspace, which b must not see.
    const std::vector<double> ra = Evaluate(*a, 0.5, xa);
    const std::vector<double> rb = Evaluate(*b, 0.5, xb);
    EXPECT_TRUE(SameBits(Flatten(a->observe(0.5, xa)), Flatten(a_alone->observe(0.5, xa))));
    EXPECT_TRUE(SameBits(ra, Evaluate(*a_alone, 0.5, xa)));
    EXPECT_TRUE(SameBits(rb, Evaluate(*b_alone, 0.5, xb)));
  }
}

TEST_P(SharedPlan, SharedRobotsIntegrateBitIdenticallyToUnsharedOnes) {
  const Drive drive = GetParam();
  const RobotParams p = preset("paper");
  auto shared1 = make_robot_model(ModelKind::bond_graph, drive, p);
  auto shared2 = make_robot_model(ModelKind::bond_graph, drive, p);
  auto alone = make_bond_graph_robot(drive, p);
  const std::vector<double> reference = CircleRun(*alone);
  EXPECT_TRUE(SameBits(CircleRun(*shared1), reference));
  EXPECT_TRUE(SameBits(CircleRun(*shared2), reference));
}

TEST_P(SharedPlan, ConcurrentCreationSharesAndGivesIdenticalResults) {
  const Drive drive = GetParam();
  RobotParams p1, p2;
  p1.m = 10.125;  // this test's own plans
  p2.m = 10.375;
  std::vector<double> reference[2];
  std::mt19937 rng(11);
  const std::vector<double> x = RandomState(rng, make_bond_graph_robot(drive, p1)->state_size());
  for (int k = 0; k < 2; ++k) {
    auto alone = make_bond_graph_robot(drive, k == 0 ? p1 : p2);
    alone->set_input({0.5, -0.5, 0.25});
    reference[k] = Evaluate(*alone, 0.25, x);
  }

  constexpr int kThreads = 8, kRobotsPerThread = 40;
  std::vector<std::vector<std::unique_ptr<RobotModel>>> robots(kThreads);
  std::vector<std::vector<std::vector<double>>> results(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kRobotsPerThread; ++i) {
        auto robot = make_robot_model(ModelKind::bond_graph, drive, (t + i) % 2 == 0 ? p1 : p2);
        robot->set_input({0.5, -0.5, 0.25});
        results[t].push_back(Evaluate(*robot, 0.25, x));
        robots[t].push_back(std::move(robot));
      }
    });
  }
  for (std::thread& t : threads) t.join();

  const BondGraphRobotPlan* plans[2] = {shared_plan_of(*robots[0][0]), shared_plan_of(*robots[0][1])};
  EXPECT_NE(plans[0], plans[1]);
  for (int t = 0; t < kThreads; ++t) {
    for (int i = 0; i < kRobotsPerThread; ++i) {
      const int k = (t + i) % 2;
      EXPECT_EQ(shared_plan_of(*robots[t][i]), plans[k]) << "thread " << t << " robot " << i;
      EXPECT_TRUE(SameBits(results[t][i], reference[k])) << "thread " << t << " robot " << i;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Drives, SharedPlan, ::testing::Values(Drive::torque, Drive::voltage),
                         [](const auto& info) { return to_string(info.param); });

// The engine level: instances on one CompiledBondGraph::Plan.
TEST(SharedBondGraphPlan, InstancesOnOnePlanAreIndependent) {
  const BondGraph g = build_twomr_bond_graph(Drive::voltage, preset("paper"));
  const auto plan = CompiledBondGraph::compile(g);
  CompiledBondGraph a(plan), b(plan), alone(g);
  EXPECT_EQ(a.plan(), b.plan());
  EXPECT_EQ(&a.graph(), &b.graph());
  EXPECT_NE(alone.plan(), a.plan());
  EXPECT_EQ(a.operation_count(), alone.operation_count());
  EXPECT_EQ(a.rhs_operation_count(), alone.rhs_operation_count());

  const std::size_t v1 = a.input_index("V1");
  a.set_input(v1, 2.0);
  alone.set_input(v1, 2.0);
  EXPECT_EQ(b.input(v1), 0.0);
  std::mt19937 rng(3);
  const std::vector<double> xa = RandomState(rng, a.state_size()), xb = RandomState(rng, a.state_size());
  a.evaluate(0.0, xa);
  b.evaluate(0.0, xb);
  alone.evaluate(0.0, xa);
  for (std::size_t bond = 0; bond < g.bonds().size(); ++bond) {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.effort(bond)), std::bit_cast<std::uint64_t>(alone.effort(bond)));
    EXPECT_EQ(std::bit_cast<std::uint64_t>(a.flow(bond)), std::bit_cast<std::uint64_t>(alone.flow(bond)));
  }
  EXPECT_EQ(a.supplied_power(), alone.supplied_power());
  EXPECT_NE(a.supplied_power(), b.supplied_power());
  EXPECT_THROW(CompiledBondGraph(std::shared_ptr<const CompiledBondGraph::Plan>{}), std::invalid_argument);
}

}  // namespace
}  // namespace twomr::sim
