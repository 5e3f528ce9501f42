// The compiled plan's forward-mode Jacobian against central finite differences of rhs(), and
// integrations with the analytic Jacobian against CVODE's own difference-quotient Jacobian.
//
// The graph is tests/sim/bondgraph/data/bond_graph_all_kinds.json: an atan and a tanh resistor, an MTF whose
// modulus is cos of a state, an MGY whose modulus follows a bond flow, a time-modulated flow
// source, plus every linear kind.
//
// Finite-difference bound. The central difference D(h) = (f(x+h e_j) - f(x-h e_j)) / 2h has
// truncation error c h^2 + O(h^4) and rounding error ~ eps |f| / h. With D1 = D(h) and
// D2 = D(h/2), D1 - D2 = 3/4 c h^2, so D2's truncation error is |D1 - D2| / 3: we allow
// |J - D2| <= |D1 - D2| + 16 eps S / h (S = largest |f_i| + 1, and 16 roundings of it), which
// exceeds the expected error threefold yet stays ~1e-7 relative: a wrong derivative term is
// O(1) off. h = 1e-3 (relative to |x_j| when larger) keeps truncation far above rounding, so the
// estimate is meaningful.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

BondGraph LoadAllKinds() {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/tests/sim/bondgraph/data/bond_graph_all_kinds.json";
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  return bond_graph_from_json(nlohmann::json::parse(in));
}

// Central difference of rhs with respect to x_j, column j of df/dx.
std::vector<double> CentralDifference(CompiledBondGraph& sys, double t, std::vector<double> x, std::size_t j,
                                      double h) {
  const std::size_t n = sys.state_size();
  std::vector<double> plus(n), minus(n), column(n);
  const double xj = x[j];
  x[j] = xj + h;
  sys.rhs(t, x, plus);
  x[j] = xj - h;
  sys.rhs(t, x, minus);
  for (std::size_t i = 0; i < n; ++i) column[i] = (plus[i] - minus[i]) / (2 * h);
  return column;
}

void ExpectJacobianMatchesFiniteDifferences(CompiledBondGraph& sys, std::uint32_t seed, int trials) {
  ASSERT_TRUE(sys.has_jacobian());
  const std::size_t n = sys.state_size();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> state(-1.5, 1.5), time(0.0, 3.0);
  std::vector<double> jac(n * n), f(n);
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<double> x(n);
    for (double& v : x) v = state(rng);
    const double t = time(rng);
    sys.jacobian(t, x, jac);
    sys.rhs(t, x, f);
    double scale = 1;
    for (const double v : f) scale = std::max(scale, std::abs(v));
    for (std::size_t j = 0; j < n; ++j) {
      const double h = 1e-3 * std::max(1.0, std::abs(x[j]));
      const std::vector<double> d1 = CentralDifference(sys, t, x, j, h);
      const std::vector<double> d2 = CentralDifference(sys, t, x, j, h / 2);
      for (std::size_t i = 0; i < n; ++i) {
        const double bound = std::abs(d1[i] - d2[i]) + 16 * kEps * scale / h;
        EXPECT_NEAR(jac[j * n + i], d2[i], bound)  // column-major: jac[col * n + row]
            << "d(" << sys.state_names()[i] << ")/d(" << sys.state_names()[j] << ") trial " << trial;
      }
    }
  }
}

TEST(BondGraphJacobian, MatchesCentralDifferencesAtRandomStates) {
  CompiledBondGraph sys(LoadAllKinds());
  sys.set_input(sys.input_index("u"), 0.7);
  ExpectJacobianMatchesFiniteDifferences(sys, 424242, 50);
}

TEST(BondGraphJacobian, MatchesCentralDifferencesWithoutEnergyStates) {
  CompiledBondGraph sys(LoadAllKinds(), CompileOptions{.track_energy = false});
  sys.set_input(sys.input_index("u"), -1.2);
  ExpectJacobianMatchesFiniteDifferences(sys, 77, 20);
}

TEST(BondGraphJacobian, IsNonzeroWhereTheModulationActs) {
  // Guard against a Jacobian that matches differences only because both vanish: the crank's
  // modulus depends on the angle, so the spring's rate depends on it.
  CompiledBondGraph sys(LoadAllKinds());
  sys.set_input(sys.input_index("u"), 0.7);
  const std::size_t n = sys.state_size();
  std::vector<double> x = sys.initial_state(), jac(n * n);
  x[sys.state_index("J")] = 1.0;  // the rotor turns, so the crank moves the spring
  sys.jacobian(0.2, x, jac);
  const std::size_t angle = sys.state_index("angle"), spring = sys.state_index("spring");
  EXPECT_NE(jac[angle * n + spring], 0.0);
}

// Forwards to the compiled graph and counts Jacobian calls, to see which Jacobian CVODE used.
class CountingSystem : public OdeSystem {
 public:
  explicit CountingSystem(CompiledBondGraph& inner) : inner_(inner) {}
  std::size_t state_size() const override { return inner_.state_size(); }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override { inner_.rhs(t, x, xdot); }
  bool has_jacobian() const override { return inner_.has_jacobian(); }
  void jacobian(double t, std::span<const double> x, std::span<double> jac) override {
    ++jacobian_calls;
    inner_.jacobian(t, x, jac);
  }
  std::vector<std::string> state_names() const override { return inner_.state_names(); }
  double atol_scale(std::size_t index) const override { return inner_.atol_scale(index); }
  int jacobian_calls = 0;

 private:
  CompiledBondGraph& inner_;
};

TEST(BondGraphJacobian, AnalyticAndDifferenceQuotientIntegrationsAgree) {
  // Each run is within the sum of its local tolerances, steps * (rtol |x| + atol), of the true
  // solution; so the two runs are within the sum of both (the graph's flow does not expand errors
  // by more than O(1) over these 3 s of O(1) time constants).
  CompiledBondGraph analytic_graph(LoadAllKinds()), dq_graph(LoadAllKinds());
  analytic_graph.set_input(analytic_graph.input_index("u"), 0.7);
  dq_graph.set_input(dq_graph.input_index("u"), 0.7);
  CountingSystem analytic_system(analytic_graph), dq_system(dq_graph);
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  SolverOptions dq_options = options;
  options.analytic_jacobian = true;
  dq_options.analytic_jacobian = false;
  const std::vector<double> x0 = analytic_graph.initial_state();
  Integrator analytic(analytic_system, 0.0, x0, options), dq(dq_system, 0.0, x0, dq_options);
  std::vector<double> scale(x0.size());
  for (std::size_t i = 0; i < x0.size(); ++i) scale[i] = std::abs(x0[i]);
  for (int k = 1; k <= 30; ++k) {
    const double t = 0.1 * k;
    analytic.advance_to(t);
    dq.advance_to(t);
    const double steps = static_cast<double>(analytic.stats().steps + dq.stats().steps);
    for (std::size_t i = 0; i < x0.size(); ++i) {
      scale[i] = std::max({scale[i], std::abs(analytic.x()[i]), std::abs(dq.x()[i])});
      const double bound = steps * (options.rtol * scale[i] + options.atol * analytic_graph.atol_scale(i));
      EXPECT_NEAR(analytic.x()[i], dq.x()[i], bound) << analytic_graph.state_names()[i] << " t=" << t;
    }
  }
  EXPECT_GT(analytic_system.jacobian_calls, 0) << "the analytic run used the analytic Jacobian";
  EXPECT_EQ(dq_system.jacobian_calls, 0) << "the other run used difference quotients";
}

}  // namespace
}  // namespace twomr::sim
