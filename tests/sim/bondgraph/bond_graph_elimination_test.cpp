// Storage in derivative causality, eliminated exactly (docs/bondgraph-format.md "Derivative
// causality"): the compiler reflects a dependent inertia (capacitance) through its rigid chain onto
// the storage that fixes it, reports what it did, and evaluate() still gives the eliminated bond's
// inertial effort (flow). What cannot be eliminated stays refused with a remedy.
//
//   Geared inertias   Se:tau -> 1a: I:J1, TF:n -> 1b: I:J2, R:b
//                     f_a(t) = tau/(n^2 b) (1 - exp(-n^2 b t/J)), J = J1 + n^2 J2
//   Gyrator to a C    Se:tau -> 1a: I:J1, R:b, GY:r -> 0b: C:Cb
//                     the C's effort is r f_a: an inertia r^2 Cb on shaft a
//   Parallel C        Sf:i -> 0: C:C1, C:C2, R:R      e(t) = i R (1 - exp(-t/(R (C1 + C2))))
//
// Tolerances as in bond_graph_linear_test.cpp: the graphs are passive, so the global error after
// `steps` steps is at most steps * (rtol * scale + atol), scale the solution's amplitude.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"
#include "test_util.hpp"

namespace twomr::sim {
namespace {

using test::TightSolver;

using test::Bound;

bool Mentions(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

struct Geared {
  double tau = 0.8, J1 = 2e-3, J2 = 5e-2, n = 0.25, b = 0.3;
  double J() const { return J1 + n * n * J2; }
  double k() const { return n * n * b / J(); }  // decay rate of f_a
  double f_a(double t) const { return tau / (n * n * b) * (1 - std::exp(-k() * t)); }
  double df_a(double t) const { return tau / J() * std::exp(-k() * t); }
  BondGraph graph(double initial_a = 0, double initial_b = 0) const {
    BondGraph g("geared");
    g.se("motor", tau).one("shaft_a").i("J1", J1, initial_a).tf("gear", n).one("shaft_b").i("J2", J2, initial_b)
        .r("bearing", b);
    g.bond("b_motor", "motor", "shaft_a").bond("b_J1", "shaft_a", "J1").bond("b_gin", "shaft_a", "gear")
        .bond("b_gout", "gear", "shaft_b").bond("b_J2", "shaft_b", "J2").bond("b_bearing", "shaft_b", "bearing");
    return g;
  }
};

TEST(BondGraphElimination, GearedInertiasReflectThroughTheTransformer) {
  const Geared m;
  const BondGraph g = m.graph();
  // The sequential assignment alone still finds the second inertia in derivative causality ...
  EXPECT_THROW(assign_causality(g), CausalityError);
  // ... and the compiler eliminates it: one state, J1 + n^2 J2, reported.
  CompiledBondGraph sys(g);
  const CompileReport& report = sys.report();
  EXPECT_EQ(report.path, CompileReport::Path::eliminated) << report.reason;
  ASSERT_EQ(report.eliminations.size(), 1u);
  const CompileReport::Elimination& e = report.eliminations[0];
  EXPECT_EQ(e.element, "J2");
  EXPECT_EQ(e.onto, "J1");
  EXPECT_EQ(e.through, (std::vector<std::string>{"shaft_b", "gear", "shaft_a"}));
  EXPECT_DOUBLE_EQ(e.ratio, m.n);  // f_b = n f_a
  EXPECT_DOUBLE_EQ(e.reflected, m.n * m.n * m.J2);
  EXPECT_DOUBLE_EQ(e.total, m.J());
  EXPECT_EQ(to_json(report).at("path"), "eliminated");
  EXPECT_EQ(to_json(report).at("eliminations").at(0).at("onto"), "J1");
  ASSERT_EQ(sys.state_names(), (std::vector<std::string>{"J1", "energy.supplied", "energy.dissipated"}));

  const SolverOptions options = TightSolver();
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  const std::size_t motor = sys.bond_index("b_motor"), J1 = sys.bond_index("b_J1"), J2 = sys.bond_index("b_J2");
  const std::size_t gout = sys.bond_index("b_gout"), gin = sys.bond_index("b_gin");
  const double f_scale = m.tau / (m.n * m.n * m.b);
  for (int s = 1; s <= 20; ++s) {
    const double t = 0.05 * s;
    integrator.advance_to(t);
    const std::int64_t steps = integrator.stats().steps;
    const auto x = integrator.x();
    const double bound_f = Bound(options, sys, 0, m.J() * f_scale, steps) / m.J();
    sys.evaluate(t, x);
    EXPECT_NEAR(sys.flow(J1), m.f_a(t), bound_f) << "t = " << t;
    EXPECT_NEAR(sys.flow(J2), m.n * m.f_a(t), m.n * bound_f) << "t = " << t;
    // The inertial torques of the graph as given: J df/dt on each shaft, and the gear carries the
    // second shaft's inertial and bearing torques (the effort terms depend on x only through the
    // bearing, so their error is the flow's times b).
    const double torque_bound = m.n * m.n * m.b * bound_f;
    EXPECT_NEAR(sys.effort(J1), m.J1 * m.df_a(t), m.J1 / m.J() * torque_bound + 1e-15) << "t = " << t;
    EXPECT_NEAR(sys.effort(J2), m.J2 * m.n * m.df_a(t), m.J2 * m.n / m.J() * torque_bound + 1e-15) << "t = " << t;
    EXPECT_NEAR(sys.effort(gout), m.J2 * m.n * m.df_a(t) + m.b * m.n * m.f_a(t), torque_bound / m.n) << "t = " << t;
    EXPECT_NEAR(sys.effort(gin), m.n * sys.effort(gout), 1e-15 * std::abs(sys.effort(gin)));
    // The 1-junction at shaft a balances the motor torque exactly.
    EXPECT_NEAR(sys.effort(motor), sys.effort(J1) + sys.effort(gin), 1e-14 * m.tau);
    // Energy: supplied = dissipated + kinetic energy of both inertias.
    const double kinetic = 0.5 * m.J1 * sys.flow(J1) * sys.flow(J1) + 0.5 * m.J2 * sys.flow(J2) * sys.flow(J2);
    EXPECT_NEAR(sys.stored_energy(x), kinetic, 1e-14 * kinetic);
    const double supplied = x[*sys.supplied_energy_index()], dissipated = x[*sys.dissipated_energy_index()];
    EXPECT_NEAR(supplied, dissipated + kinetic,
                Bound(options, sys, *sys.supplied_energy_index(), supplied, steps) * 3);
    EXPECT_NEAR(sys.supplied_power(), m.tau * sys.flow(J1), 1e-14 * m.tau * f_scale);
  }
}

TEST(BondGraphElimination, InitialMomentaCombineIntoTheGeneralizedMomentum) {
  // Free decay (no motor torque) from both shafts' momenta: the pair's momentum is p1 + n p2, which
  // the rigid gear shares at once: f_a(0) = (p1 + n p2) / J.
  Geared m;
  m.tau = 0;
  const double p1 = 0.01, p2 = -0.03;
  CompiledBondGraph sys(m.graph(p1, p2));
  ASSERT_EQ(sys.report().path, CompileReport::Path::eliminated);
  const std::vector<double> x0 = sys.initial_state();
  EXPECT_DOUBLE_EQ(x0[sys.state_index("J1")], p1 + m.n * p2);
  const SolverOptions options = TightSolver();
  Integrator integrator(sys, 0.0, x0, options);
  const double f0 = (p1 + m.n * p2) / m.J();
  for (int s = 1; s <= 10; ++s) {
    const double t = 0.1 * s;
    integrator.advance_to(t);
    sys.evaluate(t, integrator.x());
    const double bound_f = Bound(options, sys, 0, std::abs(p1 + m.n * p2), integrator.stats().steps) / m.J();
    EXPECT_NEAR(sys.flow(sys.bond_index("b_J1")), f0 * std::exp(-m.k() * t), bound_f) << "t = " << t;
  }
}

TEST(BondGraphElimination, GyratorTurnsACapacitorIntoAReflectedInertia) {
  // e_C = r f_a: the capacitor's energy Cb e^2/2 is an inertia r^2 Cb on shaft a.
  const double tau = 0.5, J1 = 1e-2, b = 0.2, r = 3.0, Cb = 4e-3;
  BondGraph g("gyrator_c");
  g.se("motor", tau).one("shaft").i("J1", J1).r("damper", b).gy("gy", r).zero("node").c("cap", Cb);
  g.bond("b_motor", "motor", "shaft").bond("b_J1", "shaft", "J1").bond("b_damper", "shaft", "damper")
      .bond("b_gy_in", "shaft", "gy").bond("b_gy_out", "gy", "node").bond("b_cap", "node", "cap");
  CompiledBondGraph sys(g);
  ASSERT_EQ(sys.report().path, CompileReport::Path::eliminated) << sys.report().reason;
  ASSERT_EQ(sys.report().eliminations.size(), 1u);
  EXPECT_EQ(sys.report().eliminations[0].element, "cap");
  EXPECT_DOUBLE_EQ(sys.report().eliminations[0].ratio, r);
  const double J = J1 + r * r * Cb, k = b / J;
  const SolverOptions options = TightSolver();
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  for (int s = 1; s <= 10; ++s) {
    const double t = 0.05 * s;
    integrator.advance_to(t);
    sys.evaluate(t, integrator.x());
    const double bound_f = Bound(options, sys, 0, tau / b * J, integrator.stats().steps) / J;
    const double f = tau / b * (1 - std::exp(-k * t)), df = tau / J * std::exp(-k * t);
    EXPECT_NEAR(sys.flow(sys.bond_index("b_J1")), f, bound_f) << "t = " << t;
    EXPECT_NEAR(sys.effort(sys.bond_index("b_cap")), r * f, r * bound_f) << "t = " << t;
    // The capacitor's flow, Cb de/dt = Cb r df/dt, from the second pass.
    EXPECT_NEAR(sys.flow(sys.bond_index("b_cap")), Cb * r * df, Cb * r * b / J * bound_f + 1e-15) << "t = " << t;
  }
}

TEST(BondGraphElimination, ParallelCapacitorsAddUp) {
  const double i = 2e-3, C1 = 1e-3, C2 = 3e-3, R = 500;
  BondGraph g("parallel_caps");
  g.sf("pump", i).zero("node").c("cap_a", C1).c("cap_b", C2).r("leak", R);
  g.bond("b_pump", "pump", "node").bond("b_a", "node", "cap_a").bond("b_b", "node", "cap_b")
      .bond("b_leak", "node", "leak");
  CompiledBondGraph sys(g);
  ASSERT_EQ(sys.report().path, CompileReport::Path::eliminated) << sys.report().reason;
  ASSERT_EQ(sys.report().eliminations.size(), 1u);
  EXPECT_EQ(sys.report().eliminations[0].element, "cap_b");
  EXPECT_EQ(sys.report().eliminations[0].onto, "cap_a");
  EXPECT_DOUBLE_EQ(sys.report().eliminations[0].ratio, 1.0);
  EXPECT_DOUBLE_EQ(sys.report().eliminations[0].total, C1 + C2);
  const double tc = R * (C1 + C2), e_ss = i * R;
  const SolverOptions options = TightSolver();
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  for (int s = 1; s <= 10; ++s) {
    const double t = 0.5 * tc * s;
    integrator.advance_to(t);
    const auto x = integrator.x();
    sys.evaluate(t, x);
    const double bound_e = Bound(options, sys, 0, (C1 + C2) * e_ss, integrator.stats().steps) / (C1 + C2);
    const double e = e_ss * (1 - std::exp(-t / tc));
    EXPECT_NEAR(sys.effort(sys.bond_index("b_a")), e, bound_e) << "t = " << t;
    EXPECT_NEAR(sys.effort(sys.bond_index("b_b")), e, bound_e) << "t = " << t;
    // The pump's current splits by capacitance; the leak takes e/R (errors through 1/R).
    const double charging = i - sys.effort(sys.bond_index("b_a")) / R;
    EXPECT_NEAR(sys.flow(sys.bond_index("b_a")), C1 / (C1 + C2) * charging, 1e-15 * i) << "t = " << t;
    EXPECT_NEAR(sys.flow(sys.bond_index("b_b")), C2 / (C1 + C2) * charging, 1e-15 * i) << "t = " << t;
    const double stored = 0.5 * (C1 + C2) * e * e;
    EXPECT_NEAR(sys.stored_energy(x), stored, 2 * (C1 + C2) * e_ss * bound_e + 1e-18) << "t = " << t;
  }
  // A probe of the eliminated capacitor's flow is refused (it needs evaluate()'s second pass).
  const std::vector<std::size_t> wanted{sys.bond_index("b_b")};
  EXPECT_THROW(sys.flow_probe(wanted), InputError);
}

CausalityError CompileError(const BondGraph& g) {
  try {
    CompiledBondGraph sys(g);
  } catch (const CausalityError& e) {
    return e;
  }
  ADD_FAILURE() << g.name() << " compiled";
  return CausalityError(CausalityError::Kind::conflict, {}, "", "none");
}

TEST(BondGraphElimination, InertiaFixedByAFlowSourceStaysRefusedWithTheRemedy) {
  BondGraph g("forced_mass");
  g.sf("conveyor", 1).one("velocity").i("mass", 1);
  g.bond("b_conveyor", "conveyor", "velocity").bond("b_mass", "velocity", "mass");
  const CausalityError e = CompileError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << e.what();
  EXPECT_EQ(e.elements().front(), "mass");
  EXPECT_EQ(e.junction(), "velocity");
  EXPECT_EQ(e.field(), "elements.mass");
  EXPECT_TRUE(Mentions(e.what(), "Sf 'conveyor'")) << e.what();
  EXPECT_TRUE(Mentions(e.what(), "change Sf 'conveyor' into an effort source")) << e.what();
}

TEST(BondGraphElimination, InertiaTiedThroughATimeModulatedTransformerStaysRefused) {
  // The second shaft's flow is n(t) f_a: its derivative needs dn/dt, which the plan does not have,
  // so neither elimination nor the DAE path applies (with an input's modulus, piecewise constant,
  // the DAE path does: bond_graph_dae_test.cpp).
  BondGraph g("modulated_gear");
  g.se("motor", 1).one("shaft_a").i("J1", 1).mtf("gear", Signal::time(0.5)).one("shaft_b").i("J2", 2);
  g.bond("b_motor", "motor", "shaft_a").bond("b_a", "shaft_a", "J1").bond("b_gin", "shaft_a", "gear")
      .bond("b_gout", "gear", "shaft_b").bond("b_b", "shaft_b", "J2");
  const CausalityError e = CompileError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << e.what();
  EXPECT_EQ(e.elements().front(), "J2");
  EXPECT_TRUE(Mentions(e.what(), "MTF 'gear'")) << e.what();
  EXPECT_TRUE(Mentions(e.what(), "It cannot be eliminated")) << e.what();
  EXPECT_TRUE(Mentions(e.what(), "add a compliance (C) between the two inertias")) << e.what();
  EXPECT_TRUE(Mentions(e.what(), "merge the two inertias into one")) << e.what();
}

TEST(BondGraphElimination, SignalReadingTheEliminatedStateStaysRefused) {
  Geared m;
  BondGraph g = m.graph();
  g.mse("probe", Signal::state("J2")).one("aux").r("aux_r", 1);
  g.bond("b_probe", "probe", "aux").bond("b_aux_r", "aux", "aux_r");
  const CausalityError e = CompileError(g);
  EXPECT_EQ(e.kind(), CausalityError::Kind::derivative) << e.what();
  EXPECT_TRUE(Mentions(e.what(), "'probe' reads the state of 'J2'")) << e.what();
}

TEST(BondGraphElimination, GraphsInIntegralCausalityTakeTheExplicitPath) {
  BondGraph g("rlc");
  g.se("src", 1).one("loop").i("coil", 1).r("res", 1).c("cap", 1);
  g.bond("b_src", "src", "loop").bond("b_coil", "loop", "coil").bond("b_res", "loop", "res")
      .bond("b_cap", "loop", "cap");
  CompiledBondGraph sys(g);
  EXPECT_EQ(sys.report().path, CompileReport::Path::explicit_ode);
  EXPECT_TRUE(sys.report().eliminations.empty());
  EXPECT_EQ(to_json(sys.report()).at("path"), "explicit");
}

}  // namespace
}  // namespace twomr::sim
