// The compiled plan's evaluation shortcuts keep results exact: junction sums of any length (the
// unrolled short sums and the long ones), signals of inputs evaluated when the input is set rather
// than at every call, constant zero efforts left out of the sums that read them, and sines and
// cosines of one source evaluated together.
#include <bit>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

std::uint64_t Bits(double v) { return std::bit_cast<std::uint64_t>(v); }

// Se:E -> 1 with I:mass and n linear resistors R_k = 0.1 + k: dp/dt = E - sum(R_k) p / mass.
BondGraph SeriesResistors(int n, double mass) {
  BondGraph g("series");
  g.one("j").se("E", 2.5).bond("b_E", "E", "j").i("mass", mass).bond("b_mass", "j", "mass");
  for (int k = 0; k < n; ++k) {
    std::string r = "R", bond = "b_R";
    r += std::to_string(k);
    bond += std::to_string(k);
    g.r(r, 0.1 + k).bond(bond, "j", r);
  }
  return g;
}

TEST(BondGraphPlan, JunctionSumsOfEveryLengthIncludeEveryTerm) {
  // 1 to 4 terms run unrolled, longer ones through the general sum (more than 16: its loop too).
  for (int n : {0, 1, 2, 3, 4, 5, 9, 15, 16, 17, 18, 30}) {
    const double mass = 1.7;
    CompiledBondGraph sys(SeriesResistors(n, mass));
    const std::vector<double> x = {0.9, 0.0, 0.0};
    std::vector<double> xdot(sys.state_size());
    sys.rhs(0.0, x, xdot);
    double resistance = 0;
    for (int k = 0; k < n; ++k) resistance += 0.1 + k;
    const double f = x[0] / mass;
    EXPECT_NEAR(xdot[0], 2.5 - resistance * f, 1e-13 * (1 + resistance)) << n << " resistors";
    EXPECT_NEAR(xdot[*sys.dissipated_energy_index()], resistance * f * f, 1e-13 * (1 + resistance)) << n;
    EXPECT_NEAR(xdot[*sys.supplied_energy_index()], 2.5 * f, 1e-15) << n;
    // evaluate() runs the full plan; rhs() the folded one: the same effort of the inertia.
    sys.evaluate(0.0, x);
    EXPECT_EQ(Bits(sys.effort(sys.bond_index("b_mass"))), Bits(xdot[0])) << n;
  }
}

TEST(BondGraphPlan, SignalsOfInputsFollowSetInput) {
  // MSe = 0.5 * sin(u) + 0.25, evaluated when u is set; each instance on a plan has its own.
  BondGraph g("input_signal");
  g.add_input("u");
  Signal s = Signal::input("u", 0.5);
  s.function = Signal::Function::sin;
  s.offset = 0.25;
  g.mse("drive", s).one("j").bond("b_drive", "drive", "j").i("mass", 2.0).bond("b_mass", "j", "mass");
  g.r("R", 0.3).bond("b_R", "j", "R");
  const auto plan = CompiledBondGraph::compile(g);
  CompiledBondGraph a(plan), b(plan);
  const std::vector<double> x = {0.4, 0, 0};
  std::vector<double> xa(3), xb(3), jac(9);
  const double drive_at_zero = 0.5 * std::sin(0.0) + 0.25;
  a.rhs(0.0, x, xa);
  EXPECT_NEAR(xa[0], drive_at_zero - 0.3 * 0.2, 1e-15) << "input 0 before any set_input";
  for (double u : {1.3, -0.7, 0.0, -0.0, 40.0}) {
    a.set_input(0, u);
    a.rhs(0.0, x, xa);
    b.rhs(0.0, x, xb);
    const double drive = 0.5 * std::sin(u) + 0.25;
    a.evaluate(0.0, x);
    EXPECT_EQ(Bits(a.effort(a.bond_index("b_drive"))), Bits(drive)) << u;
    EXPECT_NEAR(xa[0], drive - 0.3 * 0.2, 1e-15) << u;
    EXPECT_NEAR(xb[0], drive_at_zero - 0.3 * 0.2, 1e-15) << "b keeps input 0";
    a.jacobian(0.0, x, jac);
    EXPECT_DOUBLE_EQ(jac[0], -0.3 / 2.0) << u;
  }
}

TEST(BondGraphPlan, ZeroEffortsOfFlowIntegratorsChangeNoSumBitForBit) {
  // A flow integrator on the junction adds a state and a constant zero effort to the inertia's
  // sum: the momentum's derivative is bit for bit the one without it, at signed zeros too.
  BondGraph with = SeriesResistors(3, 1.1), without = SeriesResistors(3, 1.1);
  with.fi("position").bond("b_position", "j", "position");
  CompiledBondGraph a(with), b(without);
  std::vector<double> da(a.state_size()), db(b.state_size());
  for (double p : {0.0, -0.0, 0.3, -2.0, 1e-300}) {
    a.rhs(0.0, std::vector<double>{p, 5.0, 0, 0}, da);
    b.rhs(0.0, std::vector<double>{p, 0, 0}, db);
    EXPECT_EQ(Bits(da[0]), Bits(db[0])) << p;
    EXPECT_EQ(Bits(da[1]), Bits((1.0 / 1.1) * p)) << "the position integrates the junction's flow";
  }
}

TEST(BondGraphPlan, SineAndCosineOfOneSourceAreThoseOfSinAndCos) {
  // Sine and cosine signals of one source are evaluated together (one sincos): the values must be
  // those of std::sin and std::cos, bit for bit, for state and time sources.
  BondGraph g("sincos");
  g.one("j").i("mass", 1.3).bond("b_mass", "j", "mass").fi("angle").bond("b_angle", "j", "angle");
  Signal sa = Signal::state("angle", Signal::Function::sin, 0.7), ca = Signal::state("angle", Signal::Function::cos, -0.3);
  sa.offset = 0.1;
  Signal st = Signal::time(2.0), ct = Signal::time(0.5);
  st.function = Signal::Function::sin;
  ct.function = Signal::Function::cos;
  ct.offset = -0.2;
  g.mse("sa", sa).bond("b_sa", "sa", "j").mse("ca", ca).bond("b_ca", "ca", "j");
  g.mse("st", st).bond("b_st", "st", "j").mse("ct", ct).bond("b_ct", "ct", "j");
  CompiledBondGraph sys(g);
  std::vector<double> xdot(sys.state_size());
  for (double angle : {0.0, -0.0, 0.3, -2.5, 1e5, 1e-310}) {
    for (double t : {0.0, 1.25, -7.0}) {
      const std::vector<double> x = {0.4, angle, 0, 0};
      sys.evaluate(t, x);
      EXPECT_EQ(Bits(sys.effort(sys.bond_index("b_sa"))), Bits(0.7 * std::sin(angle) + 0.1)) << angle;
      EXPECT_EQ(Bits(sys.effort(sys.bond_index("b_ca"))), Bits(-0.3 * std::cos(angle) + 0.0)) << angle;
      EXPECT_EQ(Bits(sys.effort(sys.bond_index("b_st"))), Bits(2.0 * std::sin(t) + 0.0)) << t;
      EXPECT_EQ(Bits(sys.effort(sys.bond_index("b_ct"))), Bits(0.5 * std::cos(t) + -0.2)) << t;
      sys.rhs(t, x, xdot);
      EXPECT_EQ(Bits(xdot[0]), Bits(sys.effort(sys.bond_index("b_mass")))) << angle << " " << t;
    }
  }
}

}  // namespace
}  // namespace twomr::sim
