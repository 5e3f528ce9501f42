// Linear bond graphs against their closed-form solutions.
//
//   RC discharge      0-junction: C (q0) || R             q(t) = q0 exp(-t/RC)
//   Sf charging RC    Sf -> 0: C || R                     q(t) = f0 R C (1 - exp(-t/RC))
//   Series RLC        Se -> 1: I, R, C (under-damped)     q(t) = C V (1 - e^{-at}(cos wd t + a/wd sin wd t))
//   Mass-spring-damper 1: I:m, C:1/k, R:b; free decay for zeta < 1, = 1, > 1; force step mid-run
//   DC motor          Se -> 1(i): I:La, R:Ra, GY:kt -> 1(w): I:J, R:b   x(t) = x_ss + e^{At}(x0 - x_ss)
//   Flow integrator   Se -> 1: I:m, FI:x                  x(t) = x0 + F t^2 / 2m
//
// Storage bonds always point at the storage element (s = +1), so p = I f and q = C e are the states
// with the textbook signs (docs/bondgraph-format.md).
//
// Tolerances. CVODE (BDF, variable order) keeps each step's local error estimate below
// rtol*|x| + atol (weighted RMS norm <= 1). These graphs are passive, so their flow does not expand
// errors (in the energy norm) and the global error is at most the sum of the local errors made so
// far: bound = steps * (rtol * scale + atol), with `steps` the integrator's step count at the sample
// and `scale` the solution's amplitude over the run. For decaying systems this is loose; for
// oscillators it is what really happens: a fixed multiple of the tolerance does not hold (CVODE 6.4
// BDF on an LC over 50 periods at rtol 1e-8 drifts ~1400 local tolerances, i.e. ~0.2 per step; at
// most 0.5 per step on LC, RLC and RC runs at rtol 1e-6..1e-10). The bound still sees a 0.1% error
// in any closed-form parameter here, and modelling errors change the solution by O(scale).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <ostream>
#include <span>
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

// Integrates from t = 0 to t_end, stopping at `samples` equally spaced times, and calls
// check(t, x, steps) at each.
template <class Check>
IntegratorStats RunSamples(CompiledBondGraph& system, const SolverOptions& options, double t_end,
                           int samples, Check&& check) {
  const std::vector<double> x0 = system.initial_state();
  Integrator integrator(system, 0.0, x0, options);
  for (int k = 1; k <= samples; ++k) {
    const double t = t_end * k / samples;
    integrator.advance_to(t);
    EXPECT_DOUBLE_EQ(integrator.t(), t);
    check(t, integrator.x(), integrator.stats().steps);
  }
  return integrator.stats();
}

// q'' + 2 alpha q' + w0^2 (q - q_ss) = 0 with q(0) = q0, q'(0) = v0, solved by hand in its three
// regimes (under-, critically and over-damped).
struct Motion {
  double q;  // displacement
  double v;  // its rate
};
Motion SecondOrder(double alpha, double w0, double q_ss, double q0, double v0, double t) {
  const double a = q0 - q_ss;
  const double disc = alpha * alpha - w0 * w0;
  if (std::abs(disc) <= 1e-12 * w0 * w0) {  // critical: (a + b t) e^{-alpha t}
    const double b = v0 + alpha * a;
    const double decay = std::exp(-alpha * t);
    return {q_ss + (a + b * t) * decay, (b - alpha * (a + b * t)) * decay};
  }
  if (disc < 0) {  // under-damped: e^{-alpha t}(a cos wd t + b sin wd t)
    const double wd = std::sqrt(-disc);
    const double b = (v0 + alpha * a) / wd;
    const double decay = std::exp(-alpha * t);
    const double c = std::cos(wd * t), s = std::sin(wd * t);
    return {q_ss + decay * (a * c + b * s), decay * ((b * wd - alpha * a) * c - (a * wd + alpha * b) * s)};
  }
  // over-damped: c1 e^{l1 t} + c2 e^{l2 t}
  const double root = std::sqrt(disc);
  const double l1 = -alpha + root, l2 = -alpha - root;
  const double c1 = (v0 - l2 * a) / (l1 - l2);
  const double c2 = a - c1;
  const double e1 = std::exp(l1 * t), e2 = std::exp(l2 * t);
  return {q_ss + c1 * e1 + c2 * e2, c1 * l1 * e1 + c2 * l2 * e2};
}

using Mat2 = std::array<std::array<double, 2>, 2>;

// e^{At} for a 2x2 matrix by Cayley-Hamilton: with tau = tr(A)/2 and d = tau^2 - det(A),
// e^{At} = e^{tau t} (c(t) I + s(t) (A - tau I)), c = cosh(sqrt(d) t), s = sinh(sqrt(d) t)/sqrt(d)
// (cos/sin for d < 0, 1 and t for d = 0).
Mat2 Expm2(const Mat2& a, double t) {
  const double tau = 0.5 * (a[0][0] + a[1][1]);
  const double det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
  const double d = tau * tau - det;
  double c = 1, s = t;
  if (d > 0) {
    const double r = std::sqrt(d);
    c = std::cosh(r * t);
    s = std::sinh(r * t) / r;
  } else if (d < 0) {
    const double r = std::sqrt(-d);
    c = std::cos(r * t);
    s = std::sin(r * t) / r;
  }
  const double g = std::exp(tau * t);
  return {{{g * (c + s * (a[0][0] - tau)), g * s * a[0][1]},
           {g * s * a[1][0], g * (c + s * (a[1][1] - tau))}}};
}

TEST(BondGraphLinear, RcDischargeFollowsExponential) {
  const double resistance_ohm = 2.0, capacitance_f = 0.5, q0_c = 1.0;
  const double tau_s = resistance_ohm * capacitance_f;
  BondGraph g("rc");
  g.zero("node").c("cap", capacitance_f, q0_c).r("res", resistance_ohm);
  g.bond("b_cap", "node", "cap").bond("b_res", "node", "res");
  CompiledBondGraph rc(g);
  const SolverOptions options = TightSolver();
  const std::size_t iq = rc.state_index("cap");
  const std::size_t id = rc.dissipated_energy_index().value();
  const std::size_t is = rc.supplied_energy_index().value();
  const double e0_j = q0_c * q0_c / (2 * capacitance_f);
  const std::size_t b_res = rc.bond_index("b_res");

  RunSamples(rc, options, 5 * tau_s, 50, [&](double t, std::span<const double> x, std::int64_t steps) {
    const double q = q0_c * std::exp(-t / tau_s);
    EXPECT_NEAR(x[iq], q, Bound(options, rc, iq, q0_c, steps)) << "t=" << t;
    // All the energy lost by the capacitor went into the resistor; no source supplied any.
    const double stored_j = q * q / (2 * capacitance_f);
    EXPECT_NEAR(x[id], e0_j - stored_j, Bound(options, rc, id, e0_j, steps)) << "t=" << t;
    EXPECT_NEAR(x[is], 0.0, Bound(options, rc, is, 0.0, steps));
    // The resistor carries the capacitor voltage and the current q/RC into it.
    rc.evaluate(t, x);
    EXPECT_NEAR(rc.effort(b_res), x[iq] / capacitance_f, 1e-14);
    EXPECT_NEAR(rc.flow(b_res), x[iq] / tau_s, 1e-14);
  });
}

TEST(BondGraphLinear, FlowSourceChargesRcToSteadyState) {
  const double flow_a = 0.3, resistance_ohm = 2.0, capacitance_f = 0.5;
  const double tau_s = resistance_ohm * capacitance_f;
  const double q_ss = flow_a * resistance_ohm * capacitance_f;
  BondGraph g("sf_rc");
  g.sf("pump", flow_a).zero("node").c("cap", capacitance_f).r("res", resistance_ohm);
  g.bond("b_pump", "pump", "node").bond("b_cap", "node", "cap").bond("b_res", "node", "res");
  CompiledBondGraph sys(g);
  const SolverOptions options = TightSolver();
  const std::size_t iq = sys.state_index("cap");
  const std::size_t is = sys.supplied_energy_index().value();
  RunSamples(sys, options, 6 * tau_s, 60, [&](double t, std::span<const double> x, std::int64_t steps) {
    const double q = q_ss * (1 - std::exp(-t / tau_s));
    EXPECT_NEAR(x[iq], q, Bound(options, sys, iq, q_ss, steps)) << "t=" << t;
    // Supplied energy = integral of f0 * q/C dt, in closed form.
    const double supplied_j =
        flow_a / capacitance_f * q_ss * (t - tau_s * (1 - std::exp(-t / tau_s)));
    EXPECT_NEAR(x[is], supplied_j, Bound(options, sys, is, flow_a * q_ss / capacitance_f * 6 * tau_s, steps))
        << "t=" << t;
  });
}

TEST(BondGraphLinear, SeriesRlcStepResponseIsUnderDamped) {
  const double voltage_v = 2.0, inductance_h = 0.5, capacitance_f = 0.02, resistance_ohm = 1.0;
  const double alpha = resistance_ohm / (2 * inductance_h);
  const double w0 = 1 / std::sqrt(inductance_h * capacitance_f);
  ASSERT_LT(alpha, w0);  // under-damped (zeta = 0.1)
  const double q_ss = capacitance_f * voltage_v;
  BondGraph g("rlc");
  g.se("supply", voltage_v).one("loop").i("coil", inductance_h).r("res", resistance_ohm)
      .c("cap", capacitance_f);
  g.bond("b_supply", "supply", "loop").bond("b_coil", "loop", "coil").bond("b_res", "loop", "res")
      .bond("b_cap", "loop", "cap");
  CompiledBondGraph rlc(g);
  const SolverOptions options = TightSolver();
  const std::size_t ip = rlc.state_index("coil"), iq = rlc.state_index("cap");
  const double q_amp = 2 * q_ss;
  const double i_amp = q_ss * w0 * w0 / std::sqrt(w0 * w0 - alpha * alpha);
  const double period_s = 2 * std::numbers::pi / w0;

  RunSamples(rlc, options, 3 * period_s, 90, [&](double t, std::span<const double> x, std::int64_t steps) {
    const Motion m = SecondOrder(alpha, w0, q_ss, 0, 0, t);
    EXPECT_NEAR(x[iq], m.q, Bound(options, rlc, iq, q_amp, steps)) << "t=" << t;
    EXPECT_NEAR(x[ip], inductance_h * m.v, Bound(options, rlc, ip, inductance_h * i_amp, steps)) << "t=" << t;
  });
}

struct DampingCase {
  double zeta;
  const char* name;
};
void PrintTo(const DampingCase& c, std::ostream* os) { *os << c.name << " (zeta " << c.zeta << ")"; }

class BondGraphMassSpring : public ::testing::TestWithParam<DampingCase> {};

constexpr double kMass_kg = 2.0, kStiffness_n_m = 50.0;

BondGraph MassSpringDamper(double damping_n_s_m, double x0_m) {
  BondGraph g("msd");
  g.add_input("force_n");
  g.mse("force", Signal::input("force_n")).one("velocity").i("mass", kMass_kg)
      .c("spring", 1 / kStiffness_n_m, x0_m).r("damper", damping_n_s_m);
  g.bond("b_force", "force", "velocity").bond("b_mass", "velocity", "mass")
      .bond("b_spring", "velocity", "spring").bond("b_damper", "velocity", "damper");
  return g;
}

TEST_P(BondGraphMassSpring, FreeDecayFromInitialDisplacement) {
  const double w0 = std::sqrt(kStiffness_n_m / kMass_kg);  // 5 rad/s
  const double damping = 2 * GetParam().zeta * std::sqrt(kStiffness_n_m * kMass_kg);
  const double alpha = damping / (2 * kMass_kg);
  const double x0_m = 0.1;
  CompiledBondGraph msd(MassSpringDamper(damping, x0_m));
  const SolverOptions options = TightSolver();
  const std::size_t ip = msd.state_index("mass"), iq = msd.state_index("spring");
  // |v| <= w0 |x0| bounds the speed in every regime (energy: m v^2/2 <= k x0^2/2).
  const double p_amp = kMass_kg * w0 * x0_m;
  RunSamples(msd, options, 3 * 2 * std::numbers::pi / w0, 90, [&](double t, std::span<const double> x, std::int64_t steps) {
    const Motion m = SecondOrder(alpha, w0, 0, x0_m, 0, t);
    EXPECT_NEAR(x[iq], m.q, Bound(options, msd, iq, x0_m, steps)) << "t=" << t;
    EXPECT_NEAR(x[ip], kMass_kg * m.v, Bound(options, msd, ip, p_amp, steps)) << "t=" << t;
  });
}

TEST_P(BondGraphMassSpring, ForceStepMidRun) {
  // Free decay from x0 until t_step, then a constant force: the new equilibrium is F/k.
  const double w0 = std::sqrt(kStiffness_n_m / kMass_kg);
  const double damping = 2 * GetParam().zeta * std::sqrt(kStiffness_n_m * kMass_kg);
  const double alpha = damping / (2 * kMass_kg);
  const double x0_m = 0.1, force_n = 5.0, t_step_s = 1.0, t_end_s = 4.0;
  const double q_ss = force_n / kStiffness_n_m;
  CompiledBondGraph msd(MassSpringDamper(damping, x0_m));
  const SolverOptions options = TightSolver();
  const std::size_t ip = msd.state_index("mass"), iq = msd.state_index("spring");
  const std::size_t u = msd.input_index("force_n");
  msd.set_input(u, 0.0);
  const Motion at_step = SecondOrder(alpha, w0, 0, x0_m, 0, t_step_s);
  auto exact = [&](double t) {
    return t <= t_step_s ? SecondOrder(alpha, w0, 0, x0_m, 0, t)
                         : SecondOrder(alpha, w0, q_ss, at_step.q, at_step.v, t - t_step_s);
  };
  // Amplitudes from the energy about the current equilibrium, which never grows: after the step
  // the distance from F/k stays below d_max, and |v| <= w0 * distance.
  const double d_max = std::hypot(at_step.q - q_ss, at_step.v / w0);
  const double q_amp = std::max(x0_m, q_ss + d_max);
  const double p_amp = kMass_kg * w0 * std::max(x0_m, d_max);

  const std::vector<double> x0 = msd.initial_state();
  Integrator integrator(msd, 0.0, x0, options);
  const int samples = 80;
  for (int k = 1; k <= samples; ++k) {
    const double t = t_end_s * k / samples;
    integrator.advance_to(t);
    if (t == t_step_s) {
      msd.set_input(u, force_n);
      EXPECT_EQ(msd.input(u), force_n);
      integrator.reinit();  // the input is discontinuous here
    }
    const Motion m = exact(t);
    const std::int64_t steps = integrator.stats().steps;
    EXPECT_NEAR(integrator.x()[iq], m.q, Bound(options, msd, iq, q_amp, steps)) << "t=" << t;
    EXPECT_NEAR(integrator.x()[ip], kMass_kg * m.v, Bound(options, msd, ip, p_amp, steps)) << "t=" << t;
  }
}

INSTANTIATE_TEST_SUITE_P(BondGraphDamping, BondGraphMassSpring,
                         ::testing::Values(DampingCase{0.2, "under"}, DampingCase{1.0, "critical"},
                                           DampingCase{2.0, "over"}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(BondGraphLinear, DcMotorVoltageStepMatchesMatrixExponential) {
  const double voltage_v = 12.0, la_h = 0.01, ra_ohm = 1.0, kt_nm_a = 0.02, j_kgm2 = 1e-4,
               b_nms = 1e-5;
  BondGraph g("dc_motor");
  g.se("supply", voltage_v).one("current").i("La", la_h).r("Ra", ra_ohm).gy("kt", kt_nm_a)
      .one("speed").i("J", j_kgm2).r("b", b_nms);
  g.bond("b_supply", "supply", "current").bond("b_La", "current", "La").bond("b_Ra", "current", "Ra")
      .bond("b_kt_in", "current", "kt").bond("b_kt_out", "kt", "speed").bond("b_J", "speed", "J")
      .bond("b_b", "speed", "b");
  CompiledBondGraph motor(g);
  const SolverOptions options = TightSolver();
  const std::size_t ipl = motor.state_index("La"), ipj = motor.state_index("J");

  // x = (i, w): La i' = V - Ra i - kt w, J w' = kt i - b w.
  const Mat2 a{{{-ra_ohm / la_h, -kt_nm_a / la_h}, {kt_nm_a / j_kgm2, -b_nms / j_kgm2}}};
  const double w_ss = kt_nm_a * voltage_v / (ra_ohm * b_nms + kt_nm_a * kt_nm_a);
  const double i_ss = b_nms * w_ss / kt_nm_a;
  const double i_amp = voltage_v / ra_ohm;  // the stall current bounds |i|
  const double w_amp = w_ss;                 // w rises monotonically to w_ss (over-damped)
  RunSamples(motor, options, 1.0, 100, [&](double t, std::span<const double> x, std::int64_t steps) {
    const Mat2 e = Expm2(a, t);
    const double i = i_ss + e[0][0] * (0 - i_ss) + e[0][1] * (0 - w_ss);
    const double w = w_ss + e[1][0] * (0 - i_ss) + e[1][1] * (0 - w_ss);
    EXPECT_NEAR(x[ipl], la_h * i, Bound(options, motor, ipl, la_h * i_amp, steps)) << "t=" << t;
    EXPECT_NEAR(x[ipj], j_kgm2 * w, Bound(options, motor, ipj, j_kgm2 * w_amp, steps)) << "t=" << t;
    // The gyrator turns armature current into torque and speed into back-EMF.
    motor.evaluate(t, x);
    const double i_now = x[ipl] / la_h, w_now = x[ipj] / j_kgm2;
    EXPECT_NEAR(motor.effort(motor.bond_index("b_kt_out")), kt_nm_a * i_now, 1e-12 * std::abs(kt_nm_a * i_amp));
    EXPECT_NEAR(motor.effort(motor.bond_index("b_kt_in")), kt_nm_a * w_now, 1e-12 * std::abs(kt_nm_a * w_amp));
  });
}

TEST(BondGraphLinear, FlowIntegratorIntegratesVelocityAndTakesNoPower) {
  const double force_n = 3.0, mass_kg = 2.0, x0_m = 0.5, t_end_s = 2.0;
  BondGraph g("fi");
  g.se("push", force_n).one("velocity").i("mass", mass_kg).fi("position", x0_m);
  g.bond("b_push", "push", "velocity").bond("b_mass", "velocity", "mass")
      .bond("b_position", "velocity", "position");
  CompiledBondGraph sys(g);
  const SolverOptions options = TightSolver();
  const std::size_t ip = sys.state_index("mass"), ix = sys.state_index("position");
  const std::size_t is = sys.supplied_energy_index().value();
  EXPECT_EQ(sys.initial_state()[ix], x0_m);
  const double p_amp = force_n * t_end_s;
  const double x_amp = x0_m + force_n * t_end_s * t_end_s / (2 * mass_kg);
  RunSamples(sys, options, t_end_s, 40, [&](double t, std::span<const double> x, std::int64_t steps) {
    EXPECT_NEAR(x[ip], force_n * t, Bound(options, sys, ip, p_amp, steps)) << "t=" << t;
    EXPECT_NEAR(x[ix], x0_m + force_n * t * t / (2 * mass_kg), Bound(options, sys, ix, x_amp, steps)) << "t=" << t;
    // All the work done by the force is kinetic energy: the integrator takes none. Both sides carry
    // solver error: the supplied-energy state its own, p^2/2m that of p times p/m.
    const double kinetic_j = x[ip] * x[ip] / (2 * mass_kg);
    EXPECT_NEAR(x[is], kinetic_j,
                Bound(options, sys, is, p_amp * p_amp / (2 * mass_kg), steps) +
                    p_amp / mass_kg * Bound(options, sys, ip, p_amp, steps))
        << "t=" << t;
    sys.evaluate(t, x);
    EXPECT_EQ(sys.effort(sys.bond_index("b_position")), 0.0);
    EXPECT_DOUBLE_EQ(sys.flow(sys.bond_index("b_position")), x[ip] / mass_kg);
  });
}

}  // namespace
}  // namespace twomr::sim
