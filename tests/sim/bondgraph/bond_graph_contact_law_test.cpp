// The engine's contact elements (docs/bondgraph-format.md "Contact laws"): the one-sided power
// capacitor, the Hunt-Crossley resistor and resistors modulated by a signal.
//
// - A mass I:m meeting a one-sided spring C (e = k max(q, 0)^n) through a 1-junction is a body
//   hitting a wall: no damping, so it leaves at the speed it came (energy conservation), and the
//   engine's stored energy (p^2/2m + k q^(n+1)/(n+1)) stays at the initial kinetic energy.
// - With R:hunt_crossley(c) modulated by the spring's effort on the same junction, the normal force
//   is k q^n (1 + c q'): dividing m q'' = -k q^n (1 + c q') by (1 + c q') and integrating over the
//   contact gives g(v_out) = g(v_in) for g(v) = v - ln(1 + c v)/c (restitution independent of m, k,
//   n), and the engine's audit closes: stored + dissipated = the initial kinetic energy.
// Solver bounds: as bond_graph_linear_test.cpp, steps * (rtol * scale + atol), the global error
// of a passive system after that many steps.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../hunt_crossley_closed_form.hpp"
#include "test_util.hpp"
#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {
namespace {

using test::TightSolver;
using test::RestitutionClosedForm;

constexpr double kMass = 2.0, kStiffness = 1e4, kExponent = 1.5, kSpeed = 1.0, kGap = 0.01;

// The mass moving at kSpeed towards the spring, kGap away; with a damping c > 0, the
// Hunt-Crossley resistor too; with friction, an atan resistor on the same junction modulated by
// the spring's force, as the contact graph's friction is by the normal force.
BondGraph Impact(double damping, bool friction = false) {
  BondGraph g("impact");
  g.one("j").i("m", kMass, kMass * kSpeed).bond("b_m", "j", "m");
  g.c("wall", CapacitorLaw::one_sided_power(kStiffness, kExponent), -kGap).bond("b_wall", "j", "wall");
  if (damping > 0) {
    g.r("hc", ResistorLaw::hunt_crossley(damping).modulated_by(Signal::effort("b_wall"))).bond("b_hc", "j", "hc");
  }
  if (friction) {
    g.r("fr", ResistorLaw::atan(0.3, 50).modulated_by(Signal::effort("b_wall"))).bond("b_fr", "j", "fr");
  }
  return g;
}

struct Bounce {
  double v_out = 0;         // the mass's velocity once it has left the spring
  double worst_energy = 0;  // largest |stored + dissipated - initial kinetic| over the samples
  double dissipated = 0;
  std::int64_t steps = 0;
};

Bounce Collide(CompiledBondGraph& graph) {
  const SolverOptions solver = TightSolver();
  Integrator integrator(graph, 0.0, graph.initial_state(), solver);
  const double kinetic = 0.5 * kMass * kSpeed * kSpeed;
  const std::size_t p = graph.state_index("m"), q = graph.state_index("wall");
  Bounce b;
  for (int k = 1; k <= 200; ++k) {
    integrator.advance_to(k * 1e-3);
    const auto x = integrator.x();
    b.worst_energy = std::max(b.worst_energy, std::abs(graph.stored_energy(x) + x[*graph.dissipated_energy_index()] - kinetic));
    if (x[q] < 0 && x[p] < 0) break;  // left the spring
  }
  const auto x = integrator.x();
  EXPECT_LT(x[q], 0.0) << "still in contact";
  b.v_out = x[p] / kMass;
  b.dissipated = x[*graph.dissipated_energy_index()];
  b.steps = integrator.stats().steps;
  return b;
}

TEST(OneSidedCapacitor, ElasticImpactLeavesAtTheSpeedItCame) {
  CompiledBondGraph graph(Impact(0.0));
  EXPECT_EQ(graph.report().path, CompileReport::Path::explicit_ode);
  const Bounce b = Collide(graph);
  const SolverOptions solver = TightSolver();
  const double kinetic = 0.5 * kMass * kSpeed * kSpeed;
  EXPECT_NEAR(b.v_out, -kSpeed, test::Bound(solver, graph, graph.state_index("m"), kMass * kSpeed, b.steps) / kMass);
  EXPECT_LT(b.worst_energy, b.steps * (2 * solver.rtol * kinetic + 1e3 * solver.atol));
  EXPECT_EQ(b.dissipated, 0.0);
}

TEST(OneSidedCapacitor, PushesOnlyWhenCompressedAndStoresItsIntegral) {
  CompiledBondGraph graph(Impact(0.0));
  const std::size_t q = graph.state_index("wall"), wall = graph.bond_index("b_wall");
  std::vector<double> x = graph.initial_state();
  for (double overlap : {-0.02, 0.0, 0.003, 0.02}) {
    x[q] = overlap;
    graph.evaluate(0, x);
    const double expected = overlap > 0 ? kStiffness * std::pow(overlap, kExponent) : 0.0;
    EXPECT_EQ(graph.effort(wall), expected) << overlap;
    x[graph.state_index("m")] = 0;
    const double stored = overlap > 0 ? kStiffness * std::pow(overlap, kExponent + 1) / (kExponent + 1) : 0.0;
    EXPECT_NEAR(graph.stored_energy(x), stored, 1e-15 * std::max(1.0, stored)) << overlap;
  }
}

TEST(HuntCrossleyResistor, RestitutionIsTheClosedFormAndTheAuditCloses) {
  const double c = 0.2;
  CompiledBondGraph graph(Impact(c));
  const Bounce b = Collide(graph);
  const SolverOptions solver = TightSolver();
  const double kinetic = 0.5 * kMass * kSpeed * kSpeed;
  const double expected = RestitutionClosedForm(c, kSpeed);
  EXPECT_GT(expected, 0.5);
  EXPECT_NEAR(-b.v_out / kSpeed, expected, b.steps * (solver.rtol + solver.atol)) << "closed form " << expected;
  EXPECT_GT(b.dissipated, 0.01 * kinetic);
  EXPECT_LT(b.worst_energy, b.steps * (2 * solver.rtol * kinetic + 1e3 * solver.atol));
}

TEST(HuntCrossleyResistor, NeverPullsAndDissipates) {
  CompiledBondGraph graph(Impact(0.2));
  const std::size_t q = graph.state_index("wall"), p = graph.state_index("m");
  const std::size_t wall = graph.bond_index("b_wall"), hc = graph.bond_index("b_hc");
  std::vector<double> x = graph.initial_state();
  x[q] = 2e-3;
  for (double rate : {-20.0, -5.0, -1.0, 0.0, 1.0, 5.0}) {
    x[p] = kMass * rate;
    graph.evaluate(0, x);
    const double normal = graph.effort(wall) + graph.effort(hc);
    EXPECT_GE(normal, 0.0) << rate;
    EXPECT_GE(graph.dissipated_power(), 0.0) << rate;
    EXPECT_EQ(graph.effort(hc), graph.effort(wall) * std::max(-1.0, 0.2 * rate)) << rate;
  }
}

TEST(ModulatedResistor, IsItsLawTimesTheSignal) {
  BondGraph g("modulated");
  g.add_input("N");
  g.sf("slide", 0.01).one("j").bond("b_slide", "slide", "j");
  g.r("fr", ResistorLaw::atan(0.3, 1000).modulated_by(Signal::input("N"))).bond("b_fr", "j", "fr");
  CompiledBondGraph graph(g);
  for (double normal : {0.0, 1.0, 93.2}) {
    graph.set_input(graph.input_index("N"), normal);
    graph.evaluate(0, graph.initial_state());
    const double expected = normal * (0.3 * (2 / std::numbers::pi) * std::atan(1000 * 0.01));
    EXPECT_NEAR(graph.effort(graph.bond_index("b_fr")), expected, 4e-16 * expected);
    EXPECT_NEAR(graph.dissipated_power(), expected * 0.01, 8e-16 * expected * 0.01);
  }
}

TEST(ContactElements, AnalyticJacobianMatchesDifferences) {
  CompiledBondGraph graph(Impact(0.2, true));
  const std::size_t n = graph.state_size();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> overlap(1e-3, 5e-3), momentum(-3, 3);
  for (int trial = 0; trial < 10; ++trial) {
    std::vector<double> x = graph.initial_state();
    x[graph.state_index("wall")] = overlap(rng);
    x[graph.state_index("m")] = momentum(rng);
    std::vector<double> jac(n * n), plus(n), minus(n), xp = x;
    graph.jacobian(0, x, jac);
    for (std::size_t j = 0; j < n; ++j) {
      const double h = 1e-6 * std::max(std::abs(x[j]), 1e-3);
      xp[j] = x[j] + h;
      graph.rhs(0, xp, plus);
      xp[j] = x[j] - h;
      graph.rhs(0, xp, minus);
      xp[j] = x[j];
      for (std::size_t i = 0; i < n; ++i) {
        const double fd = (plus[i] - minus[i]) / (2 * h);
        // Central differences err by O(h^2) of the third derivative: relative 1e-6 is ample here.
        EXPECT_NEAR(jac[i + j * n], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "row " << i << " column " << j;
      }
    }
  }
}

TEST(ContactElements, BadLawsAreNamed) {
  BondGraph g("bad");
  g.one("j").i("m", 1.0).bond("b_m", "j", "m");
  g.c("wall", CapacitorLaw::one_sided_power(1e4, 0.5)).bond("b_wall", "j", "wall");
  try {
    g.validate();
    FAIL() << "exponent 0.5 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "elements.wall.law.exponent");
  }
  BondGraph h("bad_signal");
  h.one("j").i("m", 1.0).bond("b_m", "j", "m");
  h.r("hc", ResistorLaw::hunt_crossley(0.2).modulated_by(Signal::effort("nowhere"))).bond("b_hc", "j", "hc");
  try {
    h.validate();
    FAIL() << "a modulation naming no bond accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "elements.hc.law.modulation.name");
  }
  // A modulated law cannot be inverted: given its effort (a source on a 0-junction), it refuses.
  BondGraph k("effort_in");
  k.add_input("m");
  k.se("push", 1.0).zero("z").bond("b_push", "push", "z");
  k.r("r", ResistorLaw::linear(2.0).modulated_by(Signal::input("m"))).bond("b_r", "z", "r");
  EXPECT_THROW(CompiledBondGraph{k}, CausalityError);
}

TEST(ContactElements, JsonKeepsTheLaws) {
  const BondGraph g = Impact(0.2, true);
  const nlohmann::json saved = to_json(g);
  const BondGraph loaded = bond_graph_from_json(saved);
  EXPECT_EQ(to_json(loaded), saved);
  const Element& wall = loaded.element("wall");
  EXPECT_EQ(wall.capacitor_law.kind, CapacitorLaw::Kind::one_sided_power);
  EXPECT_EQ(wall.capacitor_law.stiffness, kStiffness);
  EXPECT_EQ(wall.capacitor_law.exponent, kExponent);
  const Element& hc = loaded.element("hc");
  EXPECT_EQ(hc.law.kind, ResistorLaw::Kind::hunt_crossley);
  ASSERT_TRUE(hc.law.modulation.has_value());
  EXPECT_EQ(hc.law.modulation->name, "b_wall");
}

}  // namespace
}  // namespace twomr::sim
