// IDA on DAEs with closed-form solutions: consistent initial conditions from IDACalcIC, the
// trajectory against the closed form, the analytic Jacobian against IDA's difference quotients,
// and a model failure reported as a SolverError that leaves the integrator at its last good state.
//
//   x' = -k x z, 0 = z - x    (z algebraic)    x(t) = x0 / (1 + k x0 t), z = x
//
// Tolerances: x' = -k x^2 contracts (d/dx of the right-hand side is -2 k x < 0), so the global
// error after `steps` steps is at most the sum of the local errors, steps * (rtol |x| + atol).
// The constraint is linear in z, so the Newton iteration of IDACalcIC solves it in one step, to
// rounding: its error is far below one local tolerance.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/ode/dae_system.hpp"
#include "twomr/ode/ida_integrator.hpp"

namespace twomr::sim {
namespace {

class Quadratic : public DaeSystem {
 public:
  double k = 2.0;
  double fail_after_s = 1e300;  // the residual throws beyond this time

  std::size_t state_size() const override { return 2; }
  std::vector<bool> differential() const override { return {true, false}; }
  void residual(double t, std::span<const double> y, std::span<const double> yp, std::span<double> r) override {
    if (t > fail_after_s) throw std::runtime_error("quadratic: evaluated beyond its range");
    r[0] = yp[0] + k * y[0] * y[1];
    r[1] = y[1] - y[0];
  }
  bool has_jacobian() const override { return true; }
  void jacobian(double, double cj, std::span<const double> y, std::span<const double>, std::span<double> jac) override {
    jac[0] = cj + k * y[1];  // dF0/dx (column 0)
    jac[1] = -1.0;           // dF1/dx
    jac[2] = k * y[0];       // dF0/dz (column 1)
    jac[3] = 1.0;            // dF1/dz
  }
  std::vector<std::string> state_names() const override { return {"x", "z"}; }
  double exact(double x0, double t) const { return x0 / (1 + k * x0 * t); }
};

SolverOptions Tight() {
  SolverOptions options;
  options.rtol = 1e-9;
  options.atol = 1e-12;
  return options;
}

double Bound(const SolverOptions& options, double scale, std::int64_t steps) {
  return static_cast<double>(std::max<std::int64_t>(steps, 1)) * (options.rtol * scale + options.atol);
}

TEST(IdaIntegrator, ConsistentInitialConditionsFromAWrongGuess) {
  Quadratic dae;
  const double x0 = 1.5;
  const SolverOptions options = Tight();
  const std::vector<double> y0{x0, 0.0}, yp0{0.0, 0.0};  // z and both derivatives guessed wrong
  IdaIntegrator ida(dae, 0.0, y0, yp0, options, 0.01);
  EXPECT_EQ(ida.y()[0], x0);  // the differential component is kept
  EXPECT_NEAR(ida.y()[1], x0, options.rtol * x0 + options.atol);
  EXPECT_NEAR(ida.yp()[0], -dae.k * x0 * x0, options.rtol * dae.k * x0 * x0 + options.atol);
}

TEST(IdaIntegrator, FollowsTheClosedForm) {
  Quadratic dae;
  const double x0 = 1.5;
  const SolverOptions options = Tight();
  IdaIntegrator ida(dae, 0.0, std::vector<double>{x0, 0.0}, std::vector<double>{0.0, 0.0}, options, 0.1);
  for (int s = 1; s <= 20; ++s) {
    const double t = 0.1 * s;
    ida.advance_to(t);
    ASSERT_EQ(ida.t(), t);
    const double bound = Bound(options, x0, ida.stats().steps);
    EXPECT_NEAR(ida.y()[0], dae.exact(x0, t), bound) << "t = " << t;
    // The algebraic component satisfies its constraint at every output, to the Newton tolerance.
    EXPECT_NEAR(ida.y()[1], ida.y()[0], options.rtol * x0 + options.atol) << "t = " << t;
    const double x = dae.exact(x0, t);
    EXPECT_NEAR(ida.yp()[0], -dae.k * x * x, 2 * dae.k * x0 * bound + 1e-6 * dae.k * x * x) << "t = " << t;
  }
  EXPECT_GT(ida.stats().jacobian_evals, 0);
}

TEST(IdaIntegrator, AnalyticAndDifferenceQuotientJacobiansAgree) {
  Quadratic a, b;
  const double x0 = 0.7;
  SolverOptions analytic = Tight(), dq = Tight();
  dq.analytic_jacobian = false;
  IdaIntegrator with(a, 0.0, std::vector<double>{x0, 0.0}, std::vector<double>{0.0, 0.0}, analytic, 0.1);
  IdaIntegrator without(b, 0.0, std::vector<double>{x0, 0.0}, std::vector<double>{0.0, 0.0}, dq, 0.1);
  with.advance_to(3.0);
  without.advance_to(3.0);
  const double exact = a.exact(x0, 3.0);
  EXPECT_NEAR(with.y()[0], exact, Bound(analytic, x0, with.stats().steps));
  EXPECT_NEAR(without.y()[0], exact, Bound(dq, x0, without.stats().steps));
}

TEST(IdaIntegrator, ModelFailureIsASolverErrorAndTheStateStays) {
  Quadratic dae;
  dae.fail_after_s = 0.5;
  const SolverOptions options = Tight();
  IdaIntegrator ida(dae, 0.0, std::vector<double>{1.0, 1.0}, std::vector<double>{-2.0, 0.0}, options, 0.1);
  ida.advance_to(0.4);
  const std::vector<double> good(ida.y().begin(), ida.y().end());
  try {
    ida.advance_to(1.0);
    ADD_FAILURE() << "no SolverError";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("quadratic: evaluated beyond its range"), std::string::npos) << e.what();
    EXPECT_GE(e.t_reached_s(), 0.4);
  }
  EXPECT_EQ(ida.t(), 0.4);
  EXPECT_EQ(std::vector<double>(ida.y().begin(), ida.y().end()), good);
  // Usable again once the model is: the closed form from where it stopped.
  dae.fail_after_s = 1e300;
  ida.advance_to(1.0);
  EXPECT_NEAR(ida.y()[0], dae.exact(1.0, 1.0), Bound(options, 1.0, ida.stats().steps));
}

TEST(IdaIntegrator, ReinitAfterAParameterStep) {
  Quadratic dae;
  const SolverOptions options = Tight();
  IdaIntegrator ida(dae, 0.0, std::vector<double>{1.0, 1.0}, std::vector<double>{-2.0, 0.0}, options, 0.1);
  ida.advance_to(1.0);
  const double x1 = ida.y()[0];
  dae.k = 0.5;
  ida.reinit(1.1);
  EXPECT_EQ(ida.stats().reinits, 1);
  EXPECT_EQ(ida.y()[0], x1);
  ida.advance_to(2.0);
  // After the step: x(t) = x1 / (1 + k x1 (t - 1)).
  EXPECT_NEAR(ida.y()[0], x1 / (1 + 0.5 * x1), Bound(options, 1.0, ida.stats().steps) * 2);
}

TEST(IdaIntegrator, InvalidArguments) {
  Quadratic dae;
  const SolverOptions options = Tight();
  EXPECT_THROW(IdaIntegrator(dae, 0.0, std::vector<double>{1.0}, std::vector<double>{0.0, 0.0}, options, 0.1),
               std::invalid_argument);
  EXPECT_THROW(IdaIntegrator(dae, 0.0, std::vector<double>{1.0, 1.0}, std::vector<double>{0.0, 0.0}, options, 0.0),
               std::invalid_argument);
  IdaIntegrator ida(dae, 0.0, std::vector<double>{1.0, 1.0}, std::vector<double>{-2.0, 0.0}, options, 0.1);
  ida.advance_to(0.5);
  EXPECT_THROW(ida.advance_to(0.25), std::invalid_argument);
}

}  // namespace
}  // namespace twomr::sim
