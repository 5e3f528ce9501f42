// The TWOMR with each wheel's inertia as an I of its own on the wheel shaft
// (WheelInertia::separate) against the graph robots run, where it is folded by hand into the motor
// shaft (J_m + J_w/N^2): the compiler eliminates the wheel inertias by reflecting them through the
// gears, so the two graphs have the same states and the same motion.
//
// Tolerance: the two runs differ by rounding in the reflected inertia (the compiler forms
// J_m + (1/N)^2 J_w, the builder J_m + J_w/(N N)) and by each run's own integration error. The
// graph is passive (motors, gears, Coulomb friction and the body exchange energy and lose it in
// the resistors), so each run's global error in a state is at most the sum of its local errors:
// steps * (rtol * scale + atol), scale the state's amplitude over the run (as in
// tests/sim/bondgraph/bond_graph_linear_test.cpp); the difference of two runs, at most the sum of
// their two bounds. The same holds on the DAE path (IDA, the wheel shafts' torques algebraic).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"
#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/ida_integrator.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

std::string Wheel(const char* base, int w) { return base + std::to_string(w); }

class TwomrWheelInertia : public ::testing::TestWithParam<Drive> {};

TEST_P(TwomrWheelInertia, SeparateWheelInertiasAreEliminatedOntoTheMotorShafts) {
  const Drive drive = GetParam();
  const RobotParams& p = preset("paper");
  CompiledBondGraph folded(build_twomr_bond_graph(drive, p));
  CompiledBondGraph separate(build_twomr_bond_graph(drive, p, WheelInertia::separate));
  EXPECT_EQ(folded.report().path, CompileReport::Path::explicit_ode);
  ASSERT_EQ(separate.report().path, CompileReport::Path::eliminated) << separate.report().reason;
  ASSERT_EQ(separate.report().eliminations.size(), 3u);
  for (int w = 1; w <= 3; ++w) {
    const CompileReport::Elimination& e = separate.report().eliminations[static_cast<std::size_t>(w - 1)];
    EXPECT_EQ(e.element, Wheel("Jw", w));
    EXPECT_EQ(e.onto, Wheel("Jm", w));
    EXPECT_EQ(e.through, (std::vector<std::string>{Wheel("1_phi", w), Wheel("N", w), Wheel("1_wm", w)}));
    EXPECT_DOUBLE_EQ(e.ratio, 1.0 / p.N);
    EXPECT_DOUBLE_EQ(e.total, p.Jm + p.Jw / (p.N * p.N));
  }
  ASSERT_EQ(separate.state_names(), folded.state_names());

  // The same commands on both, from rest, for half a second.
  const char* input = drive == Drive::torque ? "tau" : "V";
  const double level = drive == Drive::torque ? 0.05 : 6.0;
  const double commands[3] = {level, -0.5 * level, 0.25 * level};
  for (CompiledBondGraph* g : {&folded, &separate}) {
    for (int w = 1; w <= 3; ++w) g->set_input(g->input_index(Wheel(input, w)), commands[w - 1]);
  }
  const SolverOptions options = test::TightSolver();
  Integrator a(folded, 0.0, folded.initial_state(), options), b(separate, 0.0, separate.initial_state(), options);
  const std::size_t n = folded.state_size();
  std::vector<double> scale(n, 0.0);
  for (int s = 1; s <= 50; ++s) {
    const double t = 0.01 * s;
    a.advance_to(t);
    b.advance_to(t);
    for (std::size_t i = 0; i < n; ++i) scale[i] = std::max({scale[i], std::abs(a.x()[i]), std::abs(b.x()[i])});
    const std::int64_t steps = a.stats().steps + b.stats().steps;
    for (std::size_t i = 0; i < n; ++i) {
      const double bound = static_cast<double>(steps) * (options.rtol * scale[i] + options.atol * folded.atol_scale(i));
      EXPECT_NEAR(b.x()[i], a.x()[i], bound) << folded.state_names()[i] << " at t = " << t;
    }
  }
  // The wheel shaft's inertial torque, J_w d(phi_dot)/dt = J_w (1/N) dp_m/dt / J, from the
  // eliminated graph's second pass.
  std::vector<double> xdot(n);
  separate.rhs(0.5, b.x(), xdot);
  separate.evaluate(0.5, b.x());
  for (int w = 1; w <= 3; ++w) {
    const double J = p.Jm + p.Jw / (p.N * p.N);
    const double dp = xdot[separate.state_index(Wheel("Jm", w))];
    const double expected = p.Jw / p.N * dp / J;
    EXPECT_NEAR(separate.effort(separate.bond_index(Wheel("b_Jw", w))), expected, 1e-14 * std::abs(expected) + 1e-300)
        << "wheel " << w;
    EXPECT_NEAR(separate.flow(separate.bond_index(Wheel("b_Jw", w))),
                separate.flow(separate.bond_index(Wheel("b_Jm", w))) / p.N, 1e-15);
  }
}

// The same graph on the DAE path (no elimination): each wheel shaft's inertial torque is an
// algebraic variable, IDA integrates the motor momenta with it. The bound is the one above, with
// IDA's steps for the separate graph's run.
TEST_P(TwomrWheelInertia, SeparateWheelInertiasOnTheIdaPathFollowTheFoldedGraph) {
  const Drive drive = GetParam();
  const RobotParams& p = preset("paper");
  CompiledBondGraph folded(build_twomr_bond_graph(drive, p));
  CompileOptions keep;
  keep.eliminate_dependent_storage = false;
  BondGraphDae separate(build_twomr_bond_graph(drive, p, WheelInertia::separate), keep);
  ASSERT_EQ(separate.report().path, CompileReport::Path::dae) << separate.report().reason;
  ASSERT_EQ(separate.report().algebraic.size(), 3u);
  for (int w = 1; w <= 3; ++w) {
    const CompileReport::Algebraic& a = separate.report().algebraic[static_cast<std::size_t>(w - 1)];
    EXPECT_EQ(a.element, Wheel("Jw", w));
    EXPECT_EQ(a.variable, "effort");
    EXPECT_EQ(a.cause, "derivative causality");
  }
  const char* input = drive == Drive::torque ? "tau" : "V";
  const double level = drive == Drive::torque ? 0.05 : 6.0;
  const double commands[3] = {level, -0.5 * level, 0.25 * level};
  for (int w = 1; w <= 3; ++w) {
    folded.set_input(folded.input_index(Wheel(input, w)), commands[w - 1]);
    separate.set_input(separate.input_index(Wheel(input, w)), commands[w - 1]);
  }
  const SolverOptions options = test::TightSolver();
  Integrator a(folded, 0.0, folded.initial_state(), options);
  IdaIntegrator b(separate, 0.0, separate.initial_state(), separate.initial_derivative_guess(), options, 0.5);
  // The motor shaft's state is its own momentum Jm w here, the folded inertia's (Jm + Jw/N^2) w
  // there: those two are compared as the shaft speed w, each momentum's bound over its inertia.
  const double J = p.Jm + p.Jw / (p.N * p.N);
  const std::size_t n = folded.state_size();
  std::vector<double> scale(n, 0.0), over_a(n, 1.0), over_b(n, 1.0);
  for (std::size_t i = 0; i < n; ++i) {
    if (folded.state_names()[i].rfind("Jm", 0) == 0) over_a[i] = 1.0 / J, over_b[i] = 1.0 / p.Jm;
  }
  for (int s = 1; s <= 50; ++s) {
    const double t = 0.01 * s;
    a.advance_to(t);
    b.interpolate_to(t, 0.5, 0.5);
    const std::int64_t steps = a.stats().steps + b.stats().steps;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = separate.state_index(folded.state_names()[i]);
      const double va = a.x()[i] * over_a[i], vb = b.y()[j] * over_b[i];
      scale[i] = std::max({scale[i], std::abs(va), std::abs(vb)});
      const double bound =
          static_cast<double>(steps) * (options.rtol * scale[i] + options.atol * folded.atol_scale(i) * over_b[i]);
      EXPECT_NEAR(vb, va, bound) << folded.state_names()[i] << " at t = " << t;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Drives, TwomrWheelInertia, ::testing::Values(Drive::torque, Drive::voltage),
                         [](const auto& info) { return info.param == Drive::torque ? "torque" : "voltage"; });

}  // namespace
}  // namespace twomr::sim
