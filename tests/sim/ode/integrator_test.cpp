// The CVODE integrator against closed-form solutions, and its behaviour on failure.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"

namespace twomr::sim {
namespace {

// CVODE keeps each step's local error within rtol*|x| + atol. For a flow that does not amplify
// perturbations (decay: contractive; oscillator: an isometry in (x, v/w)) the global error is at most
// the sum of the local errors of the steps taken so far. kEstimateSlack allows for the local error
// being controlled through an estimate.
constexpr double kEstimateSlack = 2.0;
double accumulated_bound(const SolverOptions& o, double magnitude, std::int64_t steps) {
  return kEstimateSlack * static_cast<double>(steps) * (o.rtol * std::abs(magnitude) + o.atol);
}
// For the stiff problem, whose fast mode has died out, a fixed multiple of the local tolerance.
double bound(const SolverOptions& o, double exact) { return 20.0 * (o.rtol * std::abs(exact) + o.atol); }

// x' = -lambda x.
class Decay : public OdeSystem {
 public:
  explicit Decay(double lambda, bool with_jacobian = true) : lambda_(lambda), with_jacobian_(with_jacobian) {}
  std::size_t state_size() const override { return 1; }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override {
    latest_t = std::max(latest_t, t);
    xdot[0] = -lambda_ * x[0];
  }
  bool has_jacobian() const override { return with_jacobian_; }
  void jacobian(double, std::span<const double>, std::span<double> jac) override {
    ++jacobian_calls;
    jac[0] = -lambda_;
  }
  std::vector<std::string> state_names() const override { return {"x"}; }
  double latest_t = -1;
  int jacobian_calls = 0;

 private:
  double lambda_;
  bool with_jacobian_;
};

// x'' = -w^2 x as x' = v, v' = -w^2 x.
class Oscillator : public OdeSystem {
 public:
  explicit Oscillator(double omega) : omega_(omega) {}
  std::size_t state_size() const override { return 2; }
  void rhs(double, std::span<const double> x, std::span<double> xdot) override {
    xdot[0] = x[1];
    xdot[1] = -omega_ * omega_ * x[0];
  }
  bool has_jacobian() const override { return true; }
  void jacobian(double, std::span<const double>, std::span<double> jac) override {
    jac[0] = 0;                   // d x'/d x
    jac[1] = -omega_ * omega_;    // d v'/d x
    jac[2] = 1;                   // d x'/d v
    jac[3] = 0;                   // d v'/d v
  }
  std::vector<std::string> state_names() const override { return {"x", "v"}; }

 private:
  double omega_;
};

// Stiff linear system x1' = -1000 x1 + 999 x2, x2' = -x2:
// x2 = x2(0) e^-t, x1 = x2(0) e^-t + (x1(0) - x2(0)) e^-1000t.
class StiffLinear : public OdeSystem {
 public:
  explicit StiffLinear(bool with_jacobian) : with_jacobian_(with_jacobian) {}
  std::size_t state_size() const override { return 2; }
  void rhs(double, std::span<const double> x, std::span<double> xdot) override {
    xdot[0] = -1000 * x[0] + 999 * x[1];
    xdot[1] = -x[1];
  }
  bool has_jacobian() const override { return with_jacobian_; }
  void jacobian(double, std::span<const double>, std::span<double> jac) override {
    ++jacobian_calls;
    jac[0] = -1000;  // column 0: d/dx1
    jac[1] = 0;
    jac[2] = 999;    // column 1: d/dx2
    jac[3] = -1;
  }
  std::vector<std::string> state_names() const override { return {"x1", "x2"}; }
  int jacobian_calls = 0;

 private:
  bool with_jacobian_;
};

// x' = x^2, x(0) = 1: x = 1/(1 - t), which blows up at t = 1.
class BlowUp : public OdeSystem {
 public:
  std::size_t state_size() const override { return 1; }
  void rhs(double, std::span<const double> x, std::span<double> xdot) override { xdot[0] = x[0] * x[0]; }
  std::vector<std::string> state_names() const override { return {"x"}; }
};

// Decays like Decay(1) but its evaluation throws past t_fail (a model bug or a broken invariant).
class ThrowsLater : public OdeSystem {
 public:
  std::size_t state_size() const override { return 1; }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override {
    if (t > 0.75) throw std::runtime_error("model exploded on purpose");
    xdot[0] = -x[0];
  }
  std::vector<std::string> state_names() const override { return {"x"}; }
};

TEST(Integrator, ExponentialDecayMatchesClosedFormWithinTolerance) {
  for (double rtol : {1e-4, 1e-6, 1e-8}) {
    SolverOptions options;
    options.rtol = rtol;
    options.atol = 1e-12;
    Decay system(2.0);
    const double x0[] = {3.0};
    Integrator integrator(system, 0.0, x0, options);
    for (int k = 1; k <= 20; ++k) {
      const double t = 0.1 * k;
      integrator.advance_to(t);
      const double exact = 3.0 * std::exp(-2.0 * t);
      const auto steps = integrator.stats().steps;
      EXPECT_NEAR(integrator.x()[0], exact, accumulated_bound(options, exact, steps))
          << "rtol " << rtol << " t " << t;
      // Not vacuous: the bound stays far below the solution itself.
      EXPECT_LT(accumulated_bound(options, exact, steps), 0.02 * exact);
    }
  }
}

TEST(Integrator, TighterToleranceGivesSmallerError) {
  auto error_at = [](double rtol) {
    SolverOptions options;
    options.rtol = rtol;
    options.atol = 1e-14;
    Decay system(1.0);
    const double x0[] = {1.0};
    Integrator integrator(system, 0.0, x0, options);
    integrator.advance_to(2.0);
    return std::abs(integrator.x()[0] - std::exp(-2.0));
  };
  EXPECT_LT(error_at(1e-8), error_at(1e-5));
}

TEST(Integrator, HarmonicOscillatorKeepsPhaseAndAmplitude) {
  SolverOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  const double omega = 2 * M_PI;  // period 1 s
  Oscillator system(omega);
  const double x0[] = {1.0, 0.0};
  Integrator integrator(system, 0.0, x0, options);
  for (int k = 1; k <= 8; ++k) {
    const double t = 0.25 * k;
    integrator.advance_to(t);
    // v has amplitude omega; its local errors are measured against that magnitude.
    const auto steps = integrator.stats().steps;
    EXPECT_NEAR(integrator.x()[0], std::cos(omega * t), accumulated_bound(options, omega, steps)) << t;
    EXPECT_NEAR(integrator.x()[1], -omega * std::sin(omega * t), accumulated_bound(options, omega, steps)) << t;
  }
  EXPECT_LT(accumulated_bound(options, omega, integrator.stats().steps), 1e-3);
}

TEST(Integrator, AnalyticAndDifferenceQuotientJacobiansAgreeOnStiffSystem) {
  auto run = [](bool analytic, int* jacobian_calls, IntegratorStats* stats) {
    SolverOptions options;
    options.rtol = 1e-7;
    options.atol = 1e-10;
    options.analytic_jacobian = analytic;
    StiffLinear system(true);
    const double x0[] = {2.0, 1.0};
    Integrator integrator(system, 0.0, x0, options);
    integrator.advance_to(1.0);
    *jacobian_calls = system.jacobian_calls;
    *stats = integrator.stats();
    return std::array<double, 2>{integrator.x()[0], integrator.x()[1]};
  };
  int analytic_calls = 0, dq_calls = 0;
  IntegratorStats analytic_stats, dq_stats;
  const auto analytic = run(true, &analytic_calls, &analytic_stats);
  const auto dq = run(false, &dq_calls, &dq_stats);
  const double x2 = std::exp(-1.0), x1 = x2 + std::exp(-1000.0);
  SolverOptions o;
  o.rtol = 1e-7;
  o.atol = 1e-10;
  EXPECT_NEAR(analytic[0], x1, bound(o, x1));
  EXPECT_NEAR(analytic[1], x2, bound(o, x2));
  EXPECT_NEAR(dq[0], x1, bound(o, x1));
  EXPECT_NEAR(dq[1], x2, bound(o, x2));
  EXPECT_GT(analytic_calls, 0);
  EXPECT_EQ(dq_calls, 0);  // the difference-quotient path never asks the system
  EXPECT_GT(analytic_stats.jacobian_evals, 0);
  EXPECT_GT(dq_stats.jacobian_evals, 0);
  // A stiff system on BDF + Newton: far fewer steps than an explicit method's 1000/s stability limit.
  EXPECT_LT(analytic_stats.steps, 1000);
}

TEST(Integrator, StopTimesAreHitExactlyAndNeverPassed) {
  Decay system(1.0);
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, SolverOptions{});
  for (int k = 1; k <= 30; ++k) {
    const double t = k * 0.1;  // mostly not representable: the stop must still be this double
    integrator.advance_to(t);
    EXPECT_EQ(integrator.t(), t);
    EXPECT_LE(system.latest_t, t) << "the right-hand side was evaluated past the stop time";
  }
}

TEST(Integrator, DenseOutputIsAccurateAndNeverCutsAStep) {
  // Outputs every 0.01 s from the interpolating polynomial: each within the accumulated local
  // tolerance of the closed form, and the step sequence the same as that of one call to the end.
  const SolverOptions options;
  Oscillator system(2.0);
  const double x0[] = {1.0, 0.0};
  Integrator sampled(system, 0.0, x0, options);
  for (int k = 1; k <= 500; ++k) {
    const double t = k * 0.01;
    sampled.interpolate_to(t);  // the first output, 0.01 s, sizes the first step
    EXPECT_EQ(sampled.t(), t);
    const double bound_now = accumulated_bound(options, 1.0, sampled.stats().steps + 1);
    EXPECT_NEAR(sampled.x()[0], std::cos(2.0 * t), bound_now) << "t = " << t;
  }
  Oscillator again(2.0);
  Integrator whole(again, 0.0, x0, options);
  whole.interpolate_to(5.0, std::numeric_limits<double>::infinity(), 0.01);
  EXPECT_EQ(whole.stats().steps, sampled.stats().steps);
  EXPECT_EQ(whole.stats().rhs_evals, sampled.stats().rhs_evals);
  EXPECT_EQ(whole.x()[0], sampled.x()[0]);
  EXPECT_EQ(whole.x()[1], sampled.x()[1]);
  // Exact stops after each sample cost steps: the reason dense output is what simulations use.
  Oscillator stopped_system(2.0);
  Integrator stopped(stopped_system, 0.0, x0, options);
  for (int k = 1; k <= 500; ++k) stopped.advance_to(k * 0.01);
  EXPECT_GT(stopped.stats().steps, whole.stats().steps);
}

// Records what a StepObserver is told, and the state inside each step from dense_state.
class StepLog : public StepObserver {
 public:
  void on_step(const Integrator& integrator, double t_begin_s, double t_end_s, std::span<const double> x_end) override {
    steps.push_back({t_begin_s, t_end_s});
    std::vector<double> at_end(x_end.size()), middle(x_end.size());
    integrator.dense_state(t_end_s, at_end);
    end_matches = end_matches && at_end[0] == x_end[0] && at_end[1] == x_end[1];
    integrator.dense_state(0.5 * (t_begin_s + t_end_s), middle);
    middles.push_back({0.5 * (t_begin_s + t_end_s), middle[0]});
  }
  void on_restart(double t_s, std::span<const double> x) override { restarts.push_back({t_s, x[0]}); }
  std::vector<std::array<double, 2>> steps, middles, restarts;
  bool end_matches = true;
};

TEST(Integrator, StepObserverSeesEveryStepAndChangesNoBit) {
  // Every CVODE step, without gaps from a restart, its end state as dense output gives it, the
  // polynomial inside it as accurate as any output; and the same bits as without an observer.
  const SolverOptions options;
  const double x0[] = {1.0, 0.0};
  Oscillator watched_system(2.0), plain_system(2.0);
  Integrator watched(watched_system, 0.0, x0, options), plain(plain_system, 0.0, x0, options);
  StepLog log;
  double x_at_restart = 0;
  watched.set_step_observer(&log);
  ASSERT_EQ(log.restarts.size(), 1u) << "told the state it starts from";
  for (int k = 1; k <= 300; ++k) {
    watched.interpolate_to(k * 0.01);
    plain.interpolate_to(k * 0.01);
    ASSERT_EQ(watched.x()[0], plain.x()[0]);
    ASSERT_EQ(watched.x()[1], plain.x()[1]);
    if (k == 150) {  // a restart: steps go on from its time
      x_at_restart = watched.x()[0];
      watched.reinit();
      plain.reinit();
    }
  }
  EXPECT_EQ(static_cast<std::int64_t>(log.steps.size()), watched.stats().steps);
  EXPECT_EQ(watched.stats().steps, plain.stats().steps);
  EXPECT_TRUE(log.end_matches);
  ASSERT_EQ(log.restarts.size(), 2u);
  EXPECT_EQ(log.restarts[1][0], 1.5);
  EXPECT_EQ(log.restarts[1][1], x_at_restart);
  // Each step begins where the last ended (to the round-off of end - h), but for the first after
  // the restart, at its time.
  double t = 0;
  int jumps = 0;
  for (const auto& [begin, end] : log.steps) {
    if (std::abs(begin - t) > 1e-12) {
      ++jumps;
      EXPECT_NEAR(begin, 1.5, 1e-12);
    }
    EXPECT_GT(end, begin);
    t = end;
  }
  EXPECT_EQ(jumps, 1);
  EXPECT_GE(t, 3.0);
  for (const auto& [when, x] : log.middles) {
    EXPECT_NEAR(x, std::cos(2.0 * when), accumulated_bound(options, 1.0, watched.stats().steps + 1)) << "t = " << when;
  }
  // Outside the last step there is no polynomial to read.
  std::vector<double> out(2);
  EXPECT_THROW(watched.dense_state(0.0, out), SolverError);
  watched.set_step_observer(nullptr);
  watched.interpolate_to(3.1);
  EXPECT_LT(static_cast<std::int64_t>(log.steps.size()), watched.stats().steps) << "detached";
}

TEST(Integrator, DenseOutputLandsOnItsStopAndNeverPassesIt) {
  Decay system(1.0);
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, SolverOptions{});
  integrator.interpolate_to(0.3, 0.7);
  EXPECT_LE(system.latest_t, 0.7);
  integrator.interpolate_to(0.7, 0.7);
  EXPECT_EQ(integrator.t(), 0.7);
  EXPECT_LE(system.latest_t, 0.7) << "the right-hand side was evaluated past the stop time";
  EXPECT_NEAR(integrator.x()[0], std::exp(-0.7), bound(SolverOptions{}, std::exp(-0.7)));
  EXPECT_THROW(integrator.interpolate_to(0.9, 0.8), std::invalid_argument);
  EXPECT_THROW(integrator.interpolate_to(0.5), std::invalid_argument);
  // The first-output time sizes the first step after a restart: it must lie ahead, and one within
  // round-off of t() falls back to the output itself rather than making CVODE give up.
  EXPECT_THROW(integrator.interpolate_to(0.9, 1.0, 0.7), std::invalid_argument);
  integrator.reinit();
  integrator.interpolate_to(0.72, std::numeric_limits<double>::infinity(), std::nextafter(0.7, 1.0));
  EXPECT_NEAR(integrator.x()[0], std::exp(-0.72), bound(SolverOptions{}, std::exp(-0.72)));
  integrator.reinit();
  integrator.advance_to(0.75);
  integrator.interpolate_to(0.7501);  // CVODE is now past 0.75 ...
  integrator.interpolate_to(0.7502, 0.7503);  // ... so this stop is one it already passed: interpolated
  EXPECT_EQ(integrator.t(), 0.7502);
  // Past the last output but inside the last step: exact advance_to interpolates there too.
  integrator.interpolate_to(0.755);
  integrator.advance_to(0.76);
  EXPECT_EQ(integrator.t(), 0.76);
  EXPECT_NEAR(integrator.x()[0], std::exp(-0.76), bound(SolverOptions{}, std::exp(-0.76)));
}

TEST(Integrator, PerStateAbsoluteToleranceUsesScale) {
  // A decaying state with a scale of 1e6 is allowed an absolute error 1e6 times larger; the run
  // therefore takes fewer steps once the state is near zero.
  class Scaled : public Decay {
   public:
    explicit Scaled(double scale) : Decay(1.0), scale_(scale) {}
    double atol_scale(std::size_t) const override { return scale_; }
    double scale_;
  };
  SolverOptions options;
  options.rtol = 1e-12;  // let atol dominate
  options.atol = 1e-10;
  auto steps = [&](double scale) {
    Scaled system(scale);
    const double x0[] = {1.0};
    Integrator integrator(system, 0.0, x0, options);
    integrator.advance_to(30.0);
    return integrator.stats().steps;
  };
  EXPECT_LT(steps(1e6), steps(1.0));
}

TEST(Integrator, FailureThrowsSolverErrorAndLeavesIntegratorUsable) {
  BlowUp system;
  SolverOptions options;
  options.max_num_steps = 5000;
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, options);
  integrator.advance_to(0.5);
  const double x_at_half = integrator.x()[0];
  EXPECT_NEAR(x_at_half, 2.0, bound(options, 2.0));
  try {
    integrator.advance_to(2.0);
    FAIL() << "integrating through the blow-up at t = 1 must fail";
  } catch (const SolverError& e) {
    EXPECT_LT(e.cvode_flag(), 0);
    EXPECT_GT(e.t_reached_s(), 0.5);
    EXPECT_LE(e.t_reached_s(), 1.0 + 1e-6);
    EXPECT_NE(std::string(e.what()).find("CV_"), std::string::npos) << e.what();
  }
  EXPECT_EQ(integrator.t(), 0.5);
  EXPECT_EQ(integrator.x()[0], x_at_half);
  // Still usable from where it was.
  integrator.advance_to(0.75);
  EXPECT_EQ(integrator.t(), 0.75);
  EXPECT_NEAR(integrator.x()[0], 4.0, 4 * bound(options, 4.0));
}

TEST(Integrator, ModelExceptionBecomesSolverErrorWithItsMessage) {
  ThrowsLater system;
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, SolverOptions{});
  integrator.advance_to(0.5);
  const double x_before = integrator.x()[0];
  try {
    integrator.advance_to(1.0);
    FAIL() << "the model throws past t = 0.75";
  } catch (const SolverError& e) {
    EXPECT_NE(std::string(e.what()).find("model exploded on purpose"), std::string::npos) << e.what();
    EXPECT_LE(e.t_reached_s(), 0.75 + 1e-12);
  }
  EXPECT_EQ(integrator.t(), 0.5);
  EXPECT_EQ(integrator.x()[0], x_before);
  integrator.advance_to(0.7);
  EXPECT_NEAR(integrator.x()[0], std::exp(-0.7), bound(SolverOptions{}, std::exp(-0.7)));
}

TEST(Integrator, ReinitAndResetRestartFromGivenState) {
  Decay system(1.0);
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, SolverOptions{});
  integrator.advance_to(1.0);
  integrator.reinit();
  integrator.advance_to(2.0);
  EXPECT_NEAR(integrator.x()[0], std::exp(-2.0), bound(SolverOptions{}, std::exp(-2.0)));
  const double restart[] = {5.0};
  integrator.reset(10.0, restart);
  EXPECT_EQ(integrator.t(), 10.0);
  integrator.advance_to(11.0);
  EXPECT_NEAR(integrator.x()[0], 5.0 * std::exp(-1.0), bound(SolverOptions{}, 5.0));
  const IntegratorStats stats = integrator.stats();
  EXPECT_EQ(stats.reinits, 2);
  EXPECT_GT(stats.steps, 0);
  EXPECT_GT(stats.rhs_evals, stats.steps);
}

// The options are checked once, by ValidSolverOptions::check, which names the option itself: the
// ode layer knows nothing of where they were read (a scenario names "solver.rtol", see
// tests/sim/scenario). An Integrator given a ValidSolverOptions has nothing left to check.
TEST(Integrator, BadOptionsAreRejectedNamingTheOption) {
  struct Case {
    SolverOptions options;
    const char* field;
    const char* message;
  };
  SolverOptions rtol, atol, max_step, steps;
  rtol.rtol = -1;
  atol.atol = std::nan("");
  max_step.max_step_s = std::numeric_limits<double>::infinity();
  steps.max_num_steps = 0;
  for (const Case& c : {Case{rtol, "rtol", "rtol must be finite and > 0 (got -1)"},
                        Case{atol, "atol", "atol must be finite and > 0 (got nan)"},
                        Case{max_step, "max_step", "max_step must be finite and > 0, or 0 for unlimited (got inf)"},
                        Case{steps, "max_num_steps", "max_num_steps must be > 0 (got 0)"}}) {
    try {
      ValidSolverOptions::check(c.options);
      ADD_FAILURE() << c.field << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.field);
      EXPECT_EQ(std::string(e.what()), c.message);
    }
    // An Integrator made from plain options checks them the same way.
    Decay system(1.0);
    const double x0[] = {1.0};
    try {
      Integrator integrator(system, 0.0, x0, c.options);
      ADD_FAILURE() << c.field << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.field);
    }
  }
  SolverOptions fine;
  fine.rtol = 1e-8;
  fine.max_step_s = 0;  // unlimited
  const ValidSolverOptions valid = ValidSolverOptions::check(fine);
  EXPECT_EQ(valid->rtol, 1e-8);
  Decay system(1.0);
  const double x0[] = {1.0};
  Integrator integrator(system, 0.0, x0, valid);
  EXPECT_EQ(integrator.options().rtol, 1e-8);
}

TEST(Integrator, MaxStepLimitsTheStepSize) {
  Decay system(1.0);
  const double x0[] = {1.0};
  SolverOptions options;
  options.max_step_s = 0.01;
  Integrator integrator(system, 0.0, x0, options);
  integrator.advance_to(1.0);
  EXPECT_GE(integrator.stats().steps, 100);
}

}  // namespace
}  // namespace twomr::sim
