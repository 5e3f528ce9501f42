// The DAE path (docs/bondgraph-format.md "Derivative causality and algebraic loops"): storage kept
// in derivative causality with its effort (flow) as an algebraic variable, and resistive loops
// torn at one resistor's flow, integrated by IDA from consistent initial conditions.
//
//   Geared inertias   Se:tau -> 1a: I:J1, TF:n -> 1b: I:J2, R:b (as bond_graph_elimination_test)
//                     f_a(t) = tau/(n^2 b) (1 - exp(-n^2 b t/J)), J = J1 + n^2 J2
//   Parallel C        Sf:i -> 0: C:C1, C:C2, R:R      e(t) = i R (1 - exp(-t/(R (C1 + C2))))
//   Differential      Se:F1 -> 1: I:J1; Se:F2 -> 1: I:J2; an inertia Jr on their relative flow
//                     M f' = F, M = [[J1 + Jr, -Jr], [-Jr, J2 + Jr]]: constant accelerations
//   Divider           Se:V -> 1: R1, R2               f = V / (R1 + R2)
//   Nonlinear divider Se:V -> 1: R1, R2 = S tanh(k f) V = R1 f + S tanh(k f), V chosen for f = f*
//   Loop with storage Se:V -> 1: I:L, R1, 0: (R2, R3 = S tanh(k f3))
//
// Tolerances. The graphs are passive (the divider has no dynamics at all), so, as for CVODE
// (bond_graph_linear_test.cpp), the global error of a state after `steps` steps is at most
// steps * (rtol * scale + atol). An algebraic variable is a function of the states solved by
// Newton's method to within one weighted tolerance (rtol |z| + atol): its error is that plus the
// states' error times its sensitivity to them.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/ida_integrator.hpp"
#include "test_util.hpp"

namespace twomr::sim {
namespace {

using test::TightSolver;

using test::Bound;

double Tol(const SolverOptions& options, double scale) { return options.rtol * std::abs(scale) + options.atol; }

IdaIntegrator Start(BondGraphDae& dae, const SolverOptions& options, double first_output_s) {
  return IdaIntegrator(dae, 0.0, dae.initial_state(), dae.initial_derivative_guess(), options, first_output_s);
}

TEST(BondGraphDae, GearedInertiasOnTheIdaPath) {
  const double tau = 0.8, J1 = 2e-3, J2 = 5e-2, n = 0.25, b = 0.3;
  const double J = J1 + n * n * J2, k = n * n * b / J, f_scale = tau / (n * n * b);
  BondGraph g("geared");
  g.se("motor", tau).one("shaft_a").i("J1", J1).tf("gear", n).one("shaft_b").i("J2", J2).r("bearing", b);
  g.bond("b_motor", "motor", "shaft_a").bond("b_J1", "shaft_a", "J1").bond("b_gin", "shaft_a", "gear")
      .bond("b_gout", "gear", "shaft_b").bond("b_J2", "shaft_b", "J2").bond("b_bearing", "shaft_b", "bearing");
  CompileOptions compile;
  compile.eliminate_dependent_storage = false;
  BondGraphDae dae(g, compile);
  const CompileReport& report = dae.report();
  ASSERT_EQ(report.path, CompileReport::Path::dae) << report.reason;
  ASSERT_EQ(report.algebraic.size(), 1u);
  EXPECT_EQ(report.algebraic[0].element, "J2");
  EXPECT_EQ(report.algebraic[0].variable, "effort");
  EXPECT_EQ(report.algebraic[0].cause, "derivative causality");
  EXPECT_EQ(report.algebraic[0].junction, "shaft_b");
  EXPECT_EQ(to_json(report).at("path"), "dae");
  EXPECT_EQ(dae.state_names(), (std::vector<std::string>{"J1", "energy.supplied", "energy.dissipated", "J2.effort"}));
  EXPECT_EQ(dae.differential(), (std::vector<bool>{true, true, true, false}));

  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.05);
  // Consistent at once: the inertial torque of J2 at rest is J2 n tau / J.
  EXPECT_NEAR(ida.y()[3], J2 * n * tau / J, Tol(options, J2 * n * tau / J));
  const std::size_t bJ1 = dae.bond_index("b_J1"), bJ2 = dae.bond_index("b_J2");
  for (int s = 1; s <= 20; ++s) {
    const double t = 0.05 * s;
    ida.advance_to(t);
    const auto y = ida.y();
    const std::int64_t steps = ida.stats().steps;
    dae.evaluate(t, y);
    const double f = f_scale * (1 - std::exp(-k * t)), df = tau / J * std::exp(-k * t);
    const double bound_f = Bound(options, dae, 0, J1 * f_scale, steps) / J1;
    EXPECT_NEAR(dae.flow(bJ1), f, bound_f) << "t = " << t;
    EXPECT_NEAR(dae.flow(bJ2), n * f, n * bound_f) << "t = " << t;
    // J2's torque depends on the state through the bearing: n J2/J * n^2 b per unit of f.
    EXPECT_NEAR(dae.effort(bJ2), J2 * n * df, J2 * n / J * n * n * b * bound_f + Tol(options, J2 * n * df))
        << "t = " << t;
    const double kinetic = 0.5 * J1 * dae.flow(bJ1) * dae.flow(bJ1) + 0.5 * J2 * dae.flow(bJ2) * dae.flow(bJ2);
    EXPECT_NEAR(dae.stored_energy(y), kinetic, 1e-14 * kinetic);
    const double supplied = y[*dae.supplied_energy_index()], dissipated = y[*dae.dissipated_energy_index()];
    // The stored energy's error is J f times the flow's; the energy states' own, their bound.
    EXPECT_NEAR(supplied, dissipated + kinetic,
                3 * Bound(options, dae, *dae.supplied_energy_index(), supplied, steps) + J * f_scale * bound_f)
        << "t = " << t;
  }
}

TEST(BondGraphDae, ParallelCapacitorsOnTheIdaPath) {
  const double i = 2e-3, C1 = 1e-3, C2 = 3e-3, R = 500;
  BondGraph g("parallel_caps");
  g.sf("pump", i).zero("node").c("cap_a", C1).c("cap_b", C2).r("leak", R);
  g.bond("b_pump", "pump", "node").bond("b_a", "node", "cap_a").bond("b_b", "node", "cap_b")
      .bond("b_leak", "node", "leak");
  CompileOptions compile;
  compile.eliminate_dependent_storage = false;
  BondGraphDae dae(g, compile);
  ASSERT_EQ(dae.report().path, CompileReport::Path::dae);
  ASSERT_EQ(dae.report().algebraic.size(), 1u);
  EXPECT_EQ(dae.report().algebraic[0].element, "cap_b");
  EXPECT_EQ(dae.report().algebraic[0].variable, "flow");
  const double tc = R * (C1 + C2), e_ss = i * R;
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.1 * tc);
  for (int s = 1; s <= 10; ++s) {
    const double t = 0.5 * tc * s;
    ida.advance_to(t);
    dae.evaluate(t, ida.y());
    const double bound_e = Bound(options, dae, 0, C1 * e_ss, ida.stats().steps) / C1;
    const double e = e_ss * (1 - std::exp(-t / tc));
    EXPECT_NEAR(dae.effort(dae.bond_index("b_a")), e, bound_e) << "t = " << t;
    EXPECT_NEAR(dae.effort(dae.bond_index("b_b")), e, bound_e) << "t = " << t;
    // cap_b takes its share of the charging current, C2 de/dt.
    const double share = C2 * e_ss / tc * std::exp(-t / tc);
    EXPECT_NEAR(dae.flow(dae.bond_index("b_b")), share, C2 / (C1 + C2) * bound_e / R + Tol(options, share))
        << "t = " << t;
  }
}

TEST(BondGraphDae, InertiaOnARelativeFlowTakesTheDaePath) {
  // Jr's flow is f1 - f2: no single reflection, so the compiler formulates a DAE by itself.
  const double F1 = 1.0, F2 = -0.5, J1 = 1.0, J2 = 2.0, Jr = 3.0;
  BondGraph g("differential");
  g.se("m1", F1).se("m2", F2).one("s1").one("s2").i("J1", J1).i("J2", J2).zero("diff").one("rel").i("Jr", Jr);
  g.bond("b_m1", "m1", "s1").bond("b_J1", "s1", "J1").bond("b_s1d", "s1", "diff")
      .bond("b_m2", "m2", "s2").bond("b_J2", "s2", "J2").bond("b_ds2", "diff", "s2")
      .bond("b_drel", "diff", "rel").bond("b_Jr", "rel", "Jr");
  EXPECT_THROW(CompiledBondGraph{g}, InputError);  // a DAE: not for the explicit integrator
  BondGraphDae dae(g);
  ASSERT_EQ(dae.report().path, CompileReport::Path::dae);
  EXPECT_NE(dae.report().reason.find("0-junction 'diff'"), std::string::npos) << dae.report().reason;
  ASSERT_EQ(dae.report().algebraic.size(), 1u);
  EXPECT_EQ(dae.report().algebraic[0].element, "Jr");
  const double det = (J1 + Jr) * (J2 + Jr) - Jr * Jr;
  const double a1 = ((J2 + Jr) * F1 + Jr * F2) / det, a2 = (Jr * F1 + (J1 + Jr) * F2) / det;
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.1);
  for (int s = 1; s <= 10; ++s) {
    const double t = 0.2 * s;
    ida.advance_to(t);
    const auto y = ida.y();
    dae.evaluate(t, y);
    const std::int64_t steps = ida.stats().steps;
    EXPECT_NEAR(dae.flow(dae.bond_index("b_J1")), a1 * t, Bound(options, dae, 0, J1 * a1 * 2, steps) / J1);
    EXPECT_NEAR(dae.flow(dae.bond_index("b_J2")), a2 * t, Bound(options, dae, 1, J2 * a2 * 2, steps) / J2);
    EXPECT_NEAR(dae.flow(dae.bond_index("b_Jr")), (a1 - a2) * t,
                Bound(options, dae, 0, J1 * a1 * 2, steps) / J1 + Bound(options, dae, 1, J2 * a2 * 2, steps) / J2);
    // Jr's effort is its inertial force, Jr (a1 - a2).
    EXPECT_NEAR(dae.effort(dae.bond_index("b_Jr")), Jr * (a1 - a2), Tol(options, Jr * (a1 - a2)) * 10);
    // No losses: the sources' work is the kinetic energy of all three inertias.
    const double supplied = y[*dae.supplied_energy_index()];
    EXPECT_NEAR(supplied, dae.stored_energy(y), 3 * Bound(options, dae, *dae.supplied_energy_index(), supplied, steps))
        << "t = " << t;
    EXPECT_EQ(y[*dae.dissipated_energy_index()], 0.0);
  }
}

TEST(BondGraphDae, ResistiveDivider) {
  const double V = 12, R1 = 100, R2 = 200, f = V / (R1 + R2);
  BondGraph g("divider");
  g.se("src", V).one("series").r("R1", R1).r("R2", R2);
  g.bond("b_src", "src", "series").bond("b_R1", "series", "R1").bond("b_R2", "series", "R2");
  BondGraphDae dae(g);
  const CompileReport& report = dae.report();
  ASSERT_EQ(report.path, CompileReport::Path::dae);
  ASSERT_EQ(report.algebraic.size(), 1u);
  EXPECT_EQ(report.algebraic[0].element, "R1");
  EXPECT_EQ(report.algebraic[0].cause, "algebraic loop");
  EXPECT_EQ(report.algebraic[0].loop, (std::vector<std::string>{"R1", "R2"}));
  EXPECT_EQ(report.algebraic[0].junction, "series");
  EXPECT_EQ(to_json(report).at("algebraic").at(0).at("loop").size(), 2u);
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.1);
  dae.evaluate(0.0, ida.y());
  EXPECT_NEAR(dae.flow(dae.bond_index("b_R1")), f, Tol(options, f));
  EXPECT_NEAR(dae.flow(dae.bond_index("b_R2")), f, Tol(options, f));
  EXPECT_NEAR(dae.effort(dae.bond_index("b_R1")), R1 * f, R1 * Tol(options, f));
  EXPECT_NEAR(dae.effort(dae.bond_index("b_R2")), R2 * f, R2 * Tol(options, f));
  ida.advance_to(2.0);
  const auto y = ida.y();
  // Energy balance: what the source supplies, the resistors dissipate, V f t of it.
  const std::size_t sup = *dae.supplied_energy_index(), dis = *dae.dissipated_energy_index();
  const std::int64_t steps = ida.stats().steps;
  EXPECT_NEAR(y[sup], V * f * 2.0, Bound(options, dae, sup, V * f * 2.0, steps) + 2.0 * V * Tol(options, f));
  EXPECT_NEAR(y[dis], y[sup], 2 * Bound(options, dae, sup, V * f * 2.0, steps));
}

TEST(BondGraphDae, NonlinearResistiveLoop) {
  // V chosen so that the loop's flow is f*: V = R1 f* + S tanh(k f*).
  const double R1 = 10, S = 2, k = 5, f_star = 0.3, V = R1 * f_star + S * std::tanh(k * f_star);
  BondGraph g("nonlinear_divider");
  g.se("src", V).one("series").r("R1", R1).r("R2", ResistorLaw::tanh(S, k));
  g.bond("b_src", "src", "series").bond("b_R1", "series", "R1").bond("b_R2", "series", "R2");
  BondGraphDae dae(g);
  ASSERT_EQ(dae.report().path, CompileReport::Path::dae);
  ASSERT_EQ(dae.report().algebraic.size(), 1u);
  // The nonlinear law needs its flow: that resistor tears the loop.
  EXPECT_EQ(dae.report().algebraic[0].element, "R2");
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.1);
  dae.evaluate(0.0, ida.y());
  EXPECT_NEAR(ida.y()[dae.state_index("R2.flow")], f_star, Tol(options, f_star));
  EXPECT_NEAR(dae.flow(dae.bond_index("b_R1")), f_star, Tol(options, f_star));
  EXPECT_NEAR(dae.effort(dae.bond_index("b_R2")), S * std::tanh(k * f_star), S * k * Tol(options, f_star));
  EXPECT_NEAR(dae.effort(dae.bond_index("b_R1")), R1 * f_star, R1 * Tol(options, f_star));
  EXPECT_NEAR(dae.supplied_power(), V * f_star, V * Tol(options, f_star));
  EXPECT_NEAR(dae.dissipated_power(), dae.supplied_power(), 1e-14 * V * f_star);
}

TEST(BondGraphDae, LoopWithStorageBalancesEnergyAndSettles) {
  // Steady state from the torn resistor's flow f3*: e* = S tanh(k f3*), f* = e*/R2 + f3*,
  // V = R1 f* + e*. L f' = V - R1 f - e(f) with e increasing in f: |f - f*| decays at least as
  // exp(-R1 t / L).
  const double L = 0.05, R1 = 2, R2 = 4, S = 1.5, k = 3, f3 = 0.2;
  const double e_star = S * std::tanh(k * f3), f_star = e_star / R2 + f3, V = R1 * f_star + e_star;
  BondGraph g("loop_with_coil");
  g.se("src", V).one("j1").i("coil", L).r("R1", R1).zero("j0").r("R2", R2).r("R3", ResistorLaw::tanh(S, k));
  g.bond("b_src", "src", "j1").bond("b_coil", "j1", "coil").bond("b_R1", "j1", "R1").bond("b_10", "j1", "j0")
      .bond("b_R2", "j0", "R2").bond("b_R3", "j0", "R3");
  BondGraphDae dae(g);
  ASSERT_EQ(dae.report().path, CompileReport::Path::dae);
  ASSERT_EQ(dae.report().algebraic.size(), 1u);
  EXPECT_EQ(dae.report().algebraic[0].element, "R3");
  EXPECT_EQ(dae.report().algebraic[0].loop, (std::vector<std::string>{"R2", "R3"}));
  EXPECT_EQ(dae.report().algebraic[0].junction, "j0");
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.01);
  const double t_end = 20 * L / R1;
  for (int s = 1; s <= 20; ++s) {
    const double t = t_end * s / 20;
    ida.advance_to(t);
    const auto y = ida.y();
    dae.evaluate(t, y);
    const std::int64_t steps = ida.stats().steps;
    const double supplied = y[*dae.supplied_energy_index()], dissipated = y[*dae.dissipated_energy_index()];
    const double stored = dae.stored_energy(y);
    EXPECT_NEAR(supplied, dissipated + stored,
                3 * Bound(options, dae, *dae.supplied_energy_index(), supplied, steps) +
                    f_star * Bound(options, dae, 0, L * f_star, steps))
        << "t = " << t;
    // The junction's law holds at every output: the coil's flow splits into R2's and R3's.
    const double f = dae.flow(dae.bond_index("b_coil"));
    EXPECT_NEAR(f, dae.flow(dae.bond_index("b_R2")) + dae.flow(dae.bond_index("b_R3")), 1e-14 + Tol(options, f));
  }
  const double flow = dae.flow(dae.bond_index("b_coil"));
  EXPECT_NEAR(flow, f_star, f_star * std::exp(-R1 * t_end / L) + Bound(options, dae, 0, L * f_star, ida.stats().steps) / L);
}

TEST(BondGraphDae, AnExplicitGraphRunsAsADaeToo) {
  // Series RLC (Se -> 1: I, R, C), under-damped, from rest: F = y' - f(y) with no algebraic
  // variable; q(t) = C V (1 - e^{-at} (cos wd t + a/wd sin wd t)), a = R/2L, wd^2 = 1/LC - a^2.
  const double V = 2, L = 0.5, R = 0.4, C = 0.1;
  BondGraph g("rlc");
  g.se("src", V).one("loop").i("coil", L).r("res", R).c("cap", C);
  g.bond("b_src", "src", "loop").bond("b_coil", "loop", "coil").bond("b_res", "loop", "res").bond("b_cap", "loop", "cap");
  BondGraphDae dae(g);
  EXPECT_EQ(dae.report().path, CompileReport::Path::explicit_ode);
  EXPECT_EQ(dae.differential(), std::vector<bool>(4, true));
  const double a = R / (2 * L), wd = std::sqrt(1 / (L * C) - a * a), q_scale = 2 * C * V;
  const SolverOptions options = TightSolver();
  IdaIntegrator ida = Start(dae, options, 0.01);
  for (int s = 1; s <= 20; ++s) {
    const double t = 0.25 * s;
    ida.advance_to(t);
    const double q = C * V * (1 - std::exp(-a * t) * (std::cos(wd * t) + a / wd * std::sin(wd * t)));
    EXPECT_NEAR(ida.y()[dae.state_index("cap")], q, Bound(options, dae, 1, q_scale, ida.stats().steps)) << "t = " << t;
  }
  // An eliminated plan is CompiledBondGraph's alone.
  BondGraph geared("geared");
  geared.se("motor", 1).one("a").i("J1", 1).tf("gear", 2).one("b").i("J2", 1);
  geared.bond("b_m", "motor", "a").bond("b_1", "a", "J1").bond("b_gi", "a", "gear").bond("b_go", "gear", "b")
      .bond("b_2", "b", "J2");
  EXPECT_THROW(BondGraphDae{geared}, InputError);
}

TEST(BondGraphDae, JacobianIsTheResidualsDerivative) {
  // dF/dy + cj dF/dy' against central differences of the residual, on a graph with both kinds of
  // algebraic variable and a nonlinear law. Central differences with step h err by O(h^2 F^(3))
  // plus rounding O(eps |F| / h); h = 1e-5 on O(1) values puts both near 1e-10, far below 1e-8.
  const double L = 0.05, J1 = 0.2, J2 = 0.7, n = 1.5;
  BondGraph g("mixed");
  g.se("src", 2).one("j1").i("coil", L).r("R1", 2).zero("j0").r("R2", 4).r("R3", ResistorLaw::tanh(1.5, 3))
      .tf("gear", n).one("j2").i("J1", J1).r("drag", 0.3).tf("gear2", 0.5).one("j3").i("J2", J2);
  g.bond("b_src", "src", "j1").bond("b_coil", "j1", "coil").bond("b_R1", "j1", "R1").bond("b_10", "j1", "j0")
      .bond("b_R2", "j0", "R2").bond("b_R3", "j0", "R3").bond("b_g", "j0", "gear").bond("b_g2", "gear", "j2")
      .bond("b_J1", "j2", "J1").bond("b_drag", "j2", "drag").bond("b_h", "j2", "gear2").bond("b_h2", "gear2", "j3")
      .bond("b_J2", "j3", "J2");
  CompileOptions compile;
  compile.eliminate_dependent_storage = false;
  BondGraphDae dae(g, compile);
  ASSERT_EQ(dae.report().path, CompileReport::Path::dae) << dae.report().reason;
  EXPECT_EQ(dae.state_names(), (std::vector<std::string>{"coil", "J1", "energy.supplied", "energy.dissipated",
                                                         "R3.flow", "J2.effort"}));
  const std::size_t size = dae.state_size();
  std::vector<double> y(size), yp(size);
  for (std::size_t i = 0; i < size; ++i) {
    y[i] = 0.3 + 0.1 * static_cast<double>(i);
    yp[i] = -0.2 + 0.05 * static_cast<double>(i);
  }
  const double cj = 7.0, h = 1e-5;
  std::vector<double> jac(size * size), plus(size), minus(size);
  dae.jacobian(0.0, cj, y, yp, jac);
  for (std::size_t k = 0; k < size; ++k) {
    std::vector<double> column(size, 0.0);
    for (int which = 0; which < 2; ++which) {  // dF/dy, then cj dF/dy'
      std::vector<double>& v = which == 0 ? y : yp;
      const double saved = v[k];
      v[k] = saved + h;
      dae.residual(0.0, y, yp, plus);
      v[k] = saved - h;
      dae.residual(0.0, y, yp, minus);
      v[k] = saved;
      for (std::size_t i = 0; i < size; ++i) column[i] += (which == 0 ? 1.0 : cj) * (plus[i] - minus[i]) / (2 * h);
    }
    for (std::size_t i = 0; i < size; ++i) {
      EXPECT_NEAR(jac[i + k * size], column[i], 1e-8 * std::max(1.0, std::abs(column[i])))
          << dae.state_names()[i] << " by " << dae.state_names()[k];
    }
  }
}

TEST(BondGraphDae, TwoNonlinearResistorsInParallelStayRefused) {
  // The coil drives a 0-junction with two nonlinear resistors: one must take the junction's
  // effort, which a law of the flow cannot.
  BondGraph g("two_frictions");
  g.se("src", 1).one("j1").i("coil", 1).zero("j0").r("Ra", ResistorLaw::tanh(1, 2)).r("Rb", ResistorLaw::atan(1, 2));
  g.bond("b_src", "src", "j1").bond("b_coil", "j1", "coil").bond("b_10", "j1", "j0").bond("b_a", "j0", "Ra")
      .bond("b_b", "j0", "Rb");
  try {
    BondGraphDae dae(g);
    ADD_FAILURE() << "compiled";
  } catch (const CausalityError& e) {
    EXPECT_EQ(e.kind(), CausalityError::Kind::conflict) << e.what();
    EXPECT_EQ(e.elements().front(), "Rb") << e.what();
    EXPECT_NE(std::string(e.what()).find("give one resistor of the loop a linear law"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace twomr::sim
