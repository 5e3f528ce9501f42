// A user-registered resistor law: a cubic drag e = k f^3 on a coasting mass,
//
//   m dv/dt = -k v^3   =>   v(t) = v0 / sqrt(1 + 2 (k/m) v0^2 t),
//
// used from C++ and from JSON (where it is named), differentiated through its registered
// derivative, and refused where its causality would need its inverse.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kDrag = 0.8;  // N s^3 / m^3
const char* const kCubic = "bond_graph_test.cubic_drag";

// Registered once per process (a name can be registered once), whatever order tests run in.
void RegisterCubicOnce() {
  static const bool registered = [] {
    register_resistor_law(
        kCubic, [](double f) { return kDrag * f * f * f; }, [](double f) { return 3 * kDrag * f * f; });
    return true;
  }();
  (void)registered;
}

constexpr double kMass_kg = 1.5, kV0_m_s = 2.0;

BondGraph CoastingMass() {
  RegisterCubicOnce();
  BondGraph g("coasting");
  g.one("velocity").i("mass", kMass_kg, kMass_kg * kV0_m_s).r("drag", ResistorLaw::custom(kCubic));
  g.bond("b_mass", "velocity", "mass").bond("b_drag", "velocity", "drag");
  return g;
}

TEST(BondGraphCustomLaw, CubicDragMatchesClosedForm) {
  CompiledBondGraph sys(CoastingMass());
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  const std::size_t ip = sys.state_index("mass"), id = sys.dissipated_energy_index().value();
  const double p_amp = kMass_kg * kV0_m_s, e0 = kMass_kg * kV0_m_s * kV0_m_s / 2;
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  for (int k = 1; k <= 50; ++k) {
    const double t = 0.1 * k;
    integrator.advance_to(t);
    const auto x = integrator.x();
    // The coasting mass only slows down, and its flow is contractive (d(-k v^3)/dv <= 0): the
    // global error stays below the sum of the local tolerances.
    const double steps = static_cast<double>(integrator.stats().steps);
    const double v = kV0_m_s / std::sqrt(1 + 2 * (kDrag / kMass_kg) * kV0_m_s * kV0_m_s * t);
    EXPECT_NEAR(x[ip], kMass_kg * v, steps * (options.rtol * p_amp + options.atol * sys.atol_scale(ip))) << "t=" << t;
    // The drag took all the kinetic energy the mass lost.
    const double lost_j = e0 - kMass_kg * v * v / 2;
    EXPECT_NEAR(x[id], lost_j, steps * (options.rtol * e0 + options.atol * sys.atol_scale(id)) +
                                   kV0_m_s * steps * (options.rtol * p_amp + options.atol * sys.atol_scale(ip)))
        << "t=" << t;
  }
}

TEST(BondGraphCustomLaw, EvaluatesThePhiItWasRegisteredWith) {
  CompiledBondGraph sys(CoastingMass());
  std::vector<double> x = sys.initial_state();
  for (const double v : {-1.3, 0.0, 0.4, 2.5}) {
    x[sys.state_index("mass")] = kMass_kg * v;
    sys.evaluate(0, x);
    const std::size_t b = sys.bond_index("b_drag");
    EXPECT_NEAR(sys.flow(b), v, 2 * kEps * std::abs(v));
    EXPECT_NEAR(sys.effort(b), kDrag * v * v * v, 8 * kEps * std::abs(kDrag * v * v * v));
    EXPECT_NEAR(sys.dissipated_power(), kDrag * v * v * v * v, 16 * kEps * kDrag * v * v * v * v);
  }
}

TEST(BondGraphCustomLaw, JacobianUsesTheRegisteredDerivative) {
  // dp'/dp = -phi'(p/m)/m = -3 k p^2 / m^3 and d(dissipated)'/dp = d(k f^4)/dp = 4 k f^3 / m,
  // exactly (no finite differences needed: the law's derivative is known in closed form).
  CompiledBondGraph sys(CoastingMass());
  const std::size_t n = sys.state_size(), ip = sys.state_index("mass"), id = sys.dissipated_energy_index().value();
  std::vector<double> x = sys.initial_state(), jac(n * n);
  for (const double p : {-2.0, 0.3, 1.7}) {
    x[ip] = p;
    sys.jacobian(0, x, jac);
    const double f = p / kMass_kg;
    const double dpdot_dp = -3 * kDrag * p * p / (kMass_kg * kMass_kg * kMass_kg);
    EXPECT_NEAR(jac[ip * n + ip], dpdot_dp, 16 * kEps * std::abs(dpdot_dp));
    EXPECT_NEAR(jac[ip * n + id], 4 * kDrag * f * f * f / kMass_kg, 16 * kEps * std::abs(4 * kDrag * f * f * f / kMass_kg));
  }
}

TEST(BondGraphCustomLaw, JsonNamesTheLawAndLoadsItBack) {
  const BondGraph g = CoastingMass();
  const nlohmann::json j = to_json(g);
  nlohmann::json law;
  for (const auto& e : j.at("elements")) {
    if (e.at("name") == "drag") law = e.at("law");
  }
  EXPECT_EQ(law, (nlohmann::json{{"kind", "custom"}, {"name", kCubic}}));
  const BondGraph loaded = bond_graph_from_json(nlohmann::json::parse(j.dump()));
  EXPECT_EQ(loaded.element("drag").law.kind, ResistorLaw::Kind::custom);
  EXPECT_EQ(loaded.element("drag").law.custom_name, kCubic);
  EXPECT_EQ(to_json(loaded), j);
  // The loaded graph runs the same law: identical dynamics at a state.
  CompiledBondGraph a(g), b(loaded);
  std::vector<double> x = a.initial_state(), da(a.state_size()), db(b.state_size());
  a.rhs(0, x, da);
  b.rhs(0, x, db);
  EXPECT_EQ(da, db);
}

TEST(BondGraphCustomLaw, NameCanBeRegisteredOnlyOnce) {
  RegisterCubicOnce();
  EXPECT_THROW(register_resistor_law(kCubic, [](double f) { return f; }, [](double) { return 1.0; }),
               std::exception);
  // The first registration still stands.
  CompiledBondGraph sys(CoastingMass());
  std::vector<double> x = sys.initial_state();
  sys.evaluate(0, x);
  EXPECT_NEAR(sys.effort(sys.bond_index("b_drag")), kDrag * kV0_m_s * kV0_m_s * kV0_m_s, 1e-14);
}

// An asymmetric passive law phi(f) = f e^f (f phi(f) >= 0) and its mirror psi(f) = -phi(-f) = f e^-f.
// The law takes the flow INTO the resistor, s*f: on a 1-junction of common flow v, a bond R -> j
// makes the resistor see -v, so it must act exactly as the mirrored law with the bond j -> R.
const char* const kAsym = "bond_graph_test.asymmetric";
const char* const kAsymMirror = "bond_graph_test.asymmetric_mirror";
void RegisterAsymmetricOnce() {
  static const bool registered = [] {
    register_resistor_law(
        kAsym, [](double f) { return f * std::exp(f); }, [](double f) { return (1 + f) * std::exp(f); });
    register_resistor_law(
        kAsymMirror, [](double f) { return f * std::exp(-f); }, [](double f) { return (1 - f) * std::exp(-f); });
    return true;
  }();
  (void)registered;
}

TEST(BondGraphCustomLaw, ReversedBondMirrorsAnAsymmetricLaw) {
  RegisterAsymmetricOnce();
  BondGraph reversed("reversed"), mirrored("mirrored");
  reversed.one("velocity").i("mass", kMass_kg).r("drag", ResistorLaw::custom(kAsym));
  reversed.bond("b_mass", "velocity", "mass").bond("b_drag", "drag", "velocity");
  mirrored.one("velocity").i("mass", kMass_kg).r("drag", ResistorLaw::custom(kAsymMirror));
  mirrored.bond("b_mass", "velocity", "mass").bond("b_drag", "velocity", "drag");
  CompiledBondGraph a(reversed), b(mirrored);
  const std::size_t n = a.state_size(), ip = a.state_index("mass");
  std::vector<double> x(n, 0.0), da(n), db(n), jac(n * n);
  for (const double v : {-2.0, -0.5, 0.7, 1.9}) {
    x[ip] = kMass_kg * v;
    a.rhs(0, x, da);
    b.rhs(0, x, db);
    // m dv/dt = -v e^-v: a drag, opposing v, in both graphs.
    EXPECT_NEAR(da[ip], -v * std::exp(-v), 8 * kEps * std::abs(v * std::exp(-v))) << "v=" << v;
    EXPECT_NEAR(db[ip], -v * std::exp(-v), 8 * kEps * std::abs(v * std::exp(-v))) << "v=" << v;
    a.evaluate(0, x);
    EXPECT_GE(a.dissipated_power(), 0.0) << "v=" << v;
    // Its derivative goes through phi' at the flow into the resistor: -(1 - v) e^-v / m.
    a.jacobian(0, x, jac);
    const double expected = -(1 - v) * std::exp(-v) / kMass_kg;
    EXPECT_NEAR(jac[ip * n + ip], expected, 16 * kEps * std::abs(expected)) << "v=" << v;
  }
}

TEST(BondGraphCustomLaw, ForcedEffortInCausalityIsAConflict) {
  // An effort source on a 0-junction would need f = phi^-1(e), which a registered law lacks.
  RegisterCubicOnce();
  BondGraph g("forced_cubic");
  g.se("src", 1).zero("node").r("drag", ResistorLaw::custom(kCubic));
  g.bond("b_src", "src", "node").bond("b_drag", "node", "drag");
  try {
    assign_causality(g);
    ADD_FAILURE() << "nonlinear resistor accepted in effort-in causality";
  } catch (const CausalityError& e) {
    EXPECT_EQ(e.kind(), CausalityError::Kind::conflict) << e.what();
  }
}

}  // namespace
}  // namespace twomr::sim
