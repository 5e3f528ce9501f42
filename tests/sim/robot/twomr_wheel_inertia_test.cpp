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
// their two bounds.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"
#include "twomr/bondgraph/bond_graph.hpp"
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

INSTANTIATE_TEST_SUITE_P(Drives, TwomrWheelInertia, ::testing::Values(Drive::torque, Drive::voltage),
                         [](const auto& info) { return info.param == Drive::torque ? "torque" : "voltage"; });

}  // namespace
}  // namespace twomr::sim
