// Power and energy: what junctions, transformers and gyrators must conserve, what modulated
// two-ports must compute, and the energy bookkeeping of whole simulations.
//
// Round-off bounds (evaluate() at a state, no solver involved): TF/GY laws are one multiplication
// (or division) per variable, so e_in*f_in and e_out*f_out are each two roundings away from the
// exact product n*e_out*f_in: |difference| <= 4 eps |P|. A power balance over a whole graph sums
// a handful of such products, each a few junction sums deep; kBalanceRoundings = 64 roundings of the
// largest term covers these small graphs (each variable is < 8 operations from the states).
//
// Solver bounds: as in bond_graph_linear_test.cpp, the global error of a passive system is at most
// the sum of the local errors, steps * (rtol * scale + atol). Energy is quadratic in the states, so
// a relative state error d gives a relative energy error 2d.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"
#include "test_util.hpp"

namespace twomr::sim {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kBalanceRoundings = 64;

using test::TightSolver;

double LocalTolerance(const SolverOptions& options, const OdeSystem& system, std::size_t index,
                      double scale) {
  return options.rtol * scale + options.atol * system.atol_scale(index);
}

std::vector<double> RandomState(std::mt19937& rng, std::size_t n, double amplitude) {
  std::uniform_real_distribution<double> uniform(-amplitude, amplitude);
  std::vector<double> x(n);
  for (double& v : x) v = uniform(rng);
  return x;
}

// Graph A: the two-ports in "flow in" causality. I1 sets the flow of 1a, so the TF gets f_in and
// the GY gets f_in from 1a and f_out from I2 on 1c.
BondGraph TwoPortsFlowCausal() {
  BondGraph g("two_ports_flow");
  g.se("src", 1.5).one("j1a").i("I1", 0.7).tf("tf", 2.5).one("j1b").r("R1", 3.0).gy("gy", 0.8)
      .one("j1c").i("I2", 1.3).r("R2", 0.4);
  g.bond("b_src", "src", "j1a").bond("b_I1", "j1a", "I1").bond("b_tf_in", "j1a", "tf")
      .bond("b_tf_out", "tf", "j1b").bond("b_R1", "j1b", "R1").bond("b_gy_in", "j1a", "gy")
      .bond("b_gy_out", "gy", "j1c").bond("b_I2", "j1c", "I2").bond("b_R2", "j1c", "R2");
  return g;
}

// Graph B: the two-ports in "effort in" causality. C1 fixes the effort of 0b, which the TF carries
// back to 1a (so R1 must set the flow there), and C1/C2 fix both efforts of the GY.
BondGraph TwoPortsEffortCausal() {
  BondGraph g("two_ports_effort");
  g.se("src", 1.5).one("j1a").r("R1", 3.0).tf("tf", -1.7).zero("j0b").c("C1", 0.6).gy("gy", 2.2)
      .zero("j0c").c("C2", 0.9).r("R2", 0.5);
  g.bond("b_src", "src", "j1a").bond("b_R1", "j1a", "R1").bond("b_tf_in", "j1a", "tf")
      .bond("b_tf_out", "tf", "j0b").bond("b_C1", "j0b", "C1").bond("b_gy_in", "j0b", "gy")
      .bond("b_gy_out", "gy", "j0c").bond("b_C2", "j0c", "C2").bond("b_R2", "j0c", "R2");
  return g;
}

// A nonlinear graph with every modulated kind: a voltage-driven coil feeds, through an MGY whose
// modulus follows the coil current, a rotor with atan friction and an angle integrator; a crank
// (MTF, modulus cos(angle)) drives a spring-damper; a flow source and a time-modulated flow source
// fill a tank that drains through a TF into a pipe with tanh losses.
BondGraph NonlinearGraph() {
  BondGraph g("nonlinear");
  g.add_input("u");
  Signal gy_modulus = Signal::flow("b_L", 0.3);
  gy_modulus.offset = 0.9;
  Signal leak = Signal::time(0.2);
  leak.function = Signal::Function::sin;
  g.mse("drive", Signal::input("u")).one("j_i").i("L", 0.8).r("Ra", 0.5).mgy("motor", gy_modulus)
      .one("j_w").i("J", 1.2).r("fric", ResistorLaw::atan(0.6, 4.0)).fi("angle", 0.3)
      .mtf("crank", Signal::state("angle", Signal::Function::cos, 1.5)).zero("j_x").c("spring", 0.7)
      .r("damp", 2.0);
  g.sf("pump", 0.4).msf("leak", leak).zero("j_p").c("tank", 1.1).tf("valve_tf", 2.0).one("j_q")
      .i("pipe", 0.6).r("valve", ResistorLaw::tanh(0.8, 1.5));
  g.bond("b_drive", "drive", "j_i").bond("b_L", "j_i", "L").bond("b_Ra", "j_i", "Ra")
      .bond("b_motor_in", "j_i", "motor").bond("b_motor_out", "motor", "j_w").bond("b_J", "j_w", "J")
      .bond("b_fric", "j_w", "fric").bond("b_angle", "j_w", "angle").bond("b_crank_in", "j_w", "crank")
      .bond("b_crank_out", "crank", "j_x").bond("b_spring", "j_x", "spring").bond("b_damp", "j_x", "damp");
  g.bond("b_pump", "pump", "j_p").bond("b_leak", "leak", "j_p").bond("b_tank", "j_p", "tank")
      .bond("b_valve_in", "j_p", "valve_tf").bond("b_valve_out", "valve_tf", "j_q")
      .bond("b_pipe", "j_q", "pipe").bond("b_valve", "j_q", "valve");
  return g;
}

struct TwoPort {
  const char* in;
  const char* out;
};

void ExpectTwoPortsConservePower(const BondGraph& graph, const std::vector<TwoPort>& ports) {
  CompiledBondGraph sys(graph);
  std::mt19937 rng(20261213);
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<double> x = RandomState(rng, sys.state_size(), 2.0);
    sys.evaluate(0.5, x);
    for (const TwoPort& port : ports) {
      const std::size_t in = sys.bond_index(port.in), out = sys.bond_index(port.out);
      const double p_in = sys.effort(in) * sys.flow(in);
      const double p_out = sys.effort(out) * sys.flow(out);
      EXPECT_NEAR(p_in, p_out, 4 * kEps * std::max(std::abs(p_in), std::abs(p_out)))
          << graph.name() << " " << port.in << " trial " << trial;
    }
  }
}

TEST(BondGraphPower, TransformerAndGyratorConservePowerInFlowCausality) {
  ExpectTwoPortsConservePower(TwoPortsFlowCausal(), {{"b_tf_in", "b_tf_out"}, {"b_gy_in", "b_gy_out"}});
}

TEST(BondGraphPower, TransformerAndGyratorConservePowerInEffortCausality) {
  ExpectTwoPortsConservePower(TwoPortsEffortCausal(), {{"b_tf_in", "b_tf_out"}, {"b_gy_in", "b_gy_out"}});
}

TEST(BondGraphPower, ModulatedTwoPortsConservePower) {
  BondGraph g = NonlinearGraph();
  CompiledBondGraph sys(g);
  sys.set_input(sys.input_index("u"), 1.3);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<double> x = RandomState(rng, sys.state_size(), 2.0);
    sys.evaluate(0.1 * trial, x);
    for (const TwoPort port : {TwoPort{"b_motor_in", "b_motor_out"}, TwoPort{"b_crank_in", "b_crank_out"},
                               TwoPort{"b_valve_in", "b_valve_out"}}) {
      const std::size_t in = sys.bond_index(port.in), out = sys.bond_index(port.out);
      const double p_in = sys.effort(in) * sys.flow(in);
      const double p_out = sys.effort(out) * sys.flow(out);
      EXPECT_NEAR(p_in, p_out, 4 * kEps * std::max(std::abs(p_in), std::abs(p_out)))
          << port.in << " trial " << trial;
    }
  }
}

TEST(BondGraphPower, TwoPortLawsHoldAtRandomStates) {
  CompiledBondGraph a(TwoPortsFlowCausal());
  CompiledBondGraph b(TwoPortsEffortCausal());
  std::mt19937 rng(99);
  for (int trial = 0; trial < 100; ++trial) {
    for (CompiledBondGraph* sys : {&a, &b}) {
      const double n = sys->graph().element("tf").value, r = sys->graph().element("gy").value;
      sys->evaluate(0, RandomState(rng, sys->state_size(), 2.0));
      const std::size_t ti = sys->bond_index("b_tf_in"), to = sys->bond_index("b_tf_out");
      const std::size_t gi = sys->bond_index("b_gy_in"), go = sys->bond_index("b_gy_out");
      // TF: e_in = n e_out, f_out = n f_in. GY: e_in = r f_out, e_out = r f_in. One rounding each
      // (a multiplication, or the division that inverts it).
      EXPECT_NEAR(sys->effort(ti), n * sys->effort(to), 2 * kEps * std::abs(sys->effort(ti)));
      EXPECT_NEAR(sys->flow(to), n * sys->flow(ti), 2 * kEps * std::abs(sys->flow(to)));
      EXPECT_NEAR(sys->effort(gi), r * sys->flow(go), 2 * kEps * std::abs(sys->effort(gi)));
      EXPECT_NEAR(sys->effort(go), r * sys->flow(gi), 2 * kEps * std::abs(sys->effort(go)));
    }
  }
}

// d/dt (stored energy) = supplied power - dissipated power at every state: junctions and two-ports
// neither create nor destroy power. Also the energy states integrate exactly these two powers.
void ExpectPowerBalance(CompiledBondGraph& sys, std::uint32_t seed) {
  const BondGraph& g = sys.graph();
  std::mt19937 rng(seed);
  std::vector<double> xdot(sys.state_size());
  const std::size_t is = sys.supplied_energy_index().value();
  const std::size_t id = sys.dissipated_energy_index().value();
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<double> x = RandomState(rng, sys.state_size(), 2.0);
    const double t = 0.05 * trial;
    sys.rhs(t, x, xdot);
    sys.evaluate(t, x);
    double stored_power = 0, magnitude = 0, stored = 0;
    for (const Element& e : g.elements()) {
      if (e.kind != ElementKind::I && e.kind != ElementKind::C) continue;
      const std::size_t k = sys.state_index(e.name);
      const double term = x[k] / e.value * xdot[k];  // dH/dx * dx/dt: f * dp/dt or e * dq/dt
      stored_power += term;
      magnitude = std::max(magnitude, std::abs(term));
      stored += x[k] * x[k] / (2 * e.value);
    }
    magnitude = std::max({magnitude, std::abs(sys.supplied_power()), std::abs(sys.dissipated_power())});
    EXPECT_NEAR(stored_power, sys.supplied_power() - sys.dissipated_power(),
                kBalanceRoundings * kEps * magnitude)
        << g.name() << " trial " << trial;
    EXPECT_DOUBLE_EQ(xdot[is], sys.supplied_power());
    EXPECT_DOUBLE_EQ(xdot[id], sys.dissipated_power());
    EXPECT_GE(sys.dissipated_power(), 0.0) << "passive resistors only take power";
    // Each term p*p/(2I) is three roundings, the sum one more per term.
    EXPECT_NEAR(sys.stored_energy(x), stored, 8 * kEps * stored);
  }
}

TEST(BondGraphPower, StoredEnergyRateEqualsSuppliedMinusDissipated) {
  CompiledBondGraph a(TwoPortsFlowCausal());
  CompiledBondGraph b(TwoPortsEffortCausal());
  CompiledBondGraph c(NonlinearGraph());
  c.set_input(c.input_index("u"), -0.7);
  ExpectPowerBalance(a, 1);
  ExpectPowerBalance(b, 2);
  ExpectPowerBalance(c, 3);
}

TEST(BondGraphPower, PowerBalanceHoldsWithReversedStorageBonds) {
  // Bonds pointing away from storage (s = -1), and into sources (a battery being charged, a drain
  // drawing flow), change signs inside the laws, never the power bookkeeping: the balance must
  // still close, with the sources' supplied power counted as what they deliver.
  BondGraph g("reversed_storage");
  g.se("src", 2.0).one("loop").i("coil", 0.5).r("res", 1.5).c("cap", 0.3).zero("node").c("cap2", 0.8)
      .r("leak", 4.0).se("battery", 0.7).sf("drain", 0.3);
  g.bond("b_src", "src", "loop").bond("b_coil", "coil", "loop").bond("b_res", "loop", "res")
      .bond("b_cap", "loop", "cap").bond("b_node", "loop", "node").bond("b_cap2", "cap2", "node")
      .bond("b_leak", "node", "leak").bond("b_battery", "loop", "battery").bond("b_drain", "node", "drain");
  CompiledBondGraph sys(g);
  ExpectPowerBalance(sys, 4);
}

// A resistor is passive whichever way its bond is drawn: the doc writes every one-port law "for the
// power flowing into the element", which is s*e*f. For a mass on a 1-junction with a linear damper b,
// p(t) = p0 exp(-b t / m) and the damper takes b f^2 >= 0, with the bond j -> R or R -> j alike.
TEST(BondGraphPower, ResistorWithReversedBondStillDissipates) {
  const double mass_kg = 1.0, damping_n_s_m = 0.5, p0 = 1.0, t_end_s = 2.0;
  for (const bool reversed : {false, true}) {
    SCOPED_TRACE(reversed ? "bond res -> velocity" : "bond velocity -> res");
    BondGraph g("damper");
    g.one("velocity").i("mass", mass_kg, p0).r("res", damping_n_s_m);
    g.bond("b_mass", "velocity", "mass");
    if (reversed) {
      g.bond("b_res", "res", "velocity");
    } else {
      g.bond("b_res", "velocity", "res");
    }
    CompiledBondGraph sys(g);
    const std::vector<double> x0 = sys.initial_state();
    sys.evaluate(0, x0);
    const double f = p0 / mass_kg;
    EXPECT_NEAR(sys.dissipated_power(), damping_n_s_m * f * f, 4 * kEps * damping_n_s_m * f * f);
    const SolverOptions options = TightSolver();
    Integrator integrator(sys, 0.0, x0, options);
    integrator.advance_to(t_end_s);
    const std::size_t ip = sys.state_index("mass");
    const double steps = static_cast<double>(integrator.stats().steps);
    EXPECT_NEAR(integrator.x()[ip], p0 * std::exp(-damping_n_s_m * t_end_s / mass_kg),
                steps * LocalTolerance(options, sys, ip, p0));
  }
}

// --- Modulated two-ports: the value of each signal source ------------------------------------

struct SignalCase {
  const char* name;
  Signal signal;
  // The expected modulus at (t, u, k, p1, angle); p1 = momentum of I1, u the drive, k an input.
  double (*expected)(double t, double u, double k, double p1, double angle);
};

constexpr double kI1 = 0.7, kI2 = 1.9, kRb = 1.3;

Signal WithOffset(Signal s, double offset) {
  s.offset = offset;
  return s;
}
Signal WithFunction(Signal s, Signal::Function f) {
  s.function = f;
  return s;
}

std::vector<SignalCase> SignalCases() {
  using F = Signal::Function;
  return {
      {"time", WithOffset(Signal::time(0.5), 1.0), [](double t, double, double, double, double) { return 0.5 * t + 1.0; }},
      {"time_sin", WithOffset(WithFunction(Signal::time(0.8), F::sin), 0.1),
       [](double t, double, double, double, double) { return 0.8 * std::sin(t) + 0.1; }},
      {"input", Signal::input("k", -2.0), [](double, double, double k, double, double) { return -2.0 * k; }},
      {"state_cos", Signal::state("angle", F::cos, 1.5),
       [](double, double, double, double, double angle) { return 1.5 * std::cos(angle); }},
      {"state_momentum", Signal::state("I1", F::linear, 0.3),
       [](double, double, double, double p1, double) { return 0.3 * p1; }},
      {"flow", Signal::flow("b_I1", 2.0), [](double, double, double, double p1, double) { return 2.0 * p1 / kI1; }},
      {"effort", WithOffset(Signal::effort("b_src", 0.25), -0.5),
       [](double, double u, double, double, double) { return 0.25 * u - 0.5; }},
  };
}

// MSe(u) -> 1a: I1, FI angle, MTF(n) -> 1b: R. f_in = p1/I1, f_out = n f_in, e_out = Rb f_out,
// e_in = n e_out; dp1/dt = u - e_in.
TEST(BondGraphModulated, TransformerFollowsEachSignalSource) {
  for (const SignalCase& c : SignalCases()) {
    SCOPED_TRACE(c.name);
    BondGraph g("mtf");
    g.add_input("u").add_input("k");
    g.mse("src", Signal::input("u")).one("j1a").i("I1", kI1).fi("angle").mtf("mtf", c.signal).one("j1b")
        .r("R", kRb);
    g.bond("b_src", "src", "j1a").bond("b_I1", "j1a", "I1").bond("b_angle", "j1a", "angle")
        .bond("b_in", "j1a", "mtf").bond("b_out", "mtf", "j1b").bond("b_R", "j1b", "R");
    CompiledBondGraph sys(g);
    std::vector<double> x(sys.state_size(), 0.0), xdot(sys.state_size());
    const std::size_t ip = sys.state_index("I1"), ia = sys.state_index("angle");
    for (const double t : {0.0, 0.4, 2.5}) {
      for (const double p1 : {-1.1, 0.6}) {
        const double u = 1.7, k = -0.45, angle = 0.3 + t;
        sys.set_input(sys.input_index("u"), u);
        sys.set_input(sys.input_index("k"), k);
        x[ip] = p1;
        x[ia] = angle;
        sys.evaluate(t, x);
        sys.rhs(t, x, xdot);
        const double n = c.expected(t, u, k, p1, angle);
        const double f_in = p1 / kI1, f_out = n * f_in, e_out = kRb * f_out, e_in = n * e_out;
        const std::size_t in = sys.bond_index("b_in"), out = sys.bond_index("b_out");
        EXPECT_NEAR(sys.flow(in), f_in, 4 * kEps * std::abs(f_in));
        EXPECT_NEAR(sys.flow(out), f_out, 8 * kEps * std::abs(f_out));
        EXPECT_NEAR(sys.effort(out), e_out, 8 * kEps * std::abs(e_out));
        EXPECT_NEAR(sys.effort(in), e_in, 16 * kEps * std::abs(e_in));
        EXPECT_NEAR(xdot[ip], u - e_in, 16 * kEps * (std::abs(u) + std::abs(e_in)));
        EXPECT_NEAR(xdot[ia], f_in, 4 * kEps * std::abs(f_in));
      }
    }
  }
}

// MSe(u) -> 1a: I1, FI angle, MGY(r) -> 1b: I2, R. f_in = p1/I1, f_out = p2/I2, e_in = r f_out,
// e_out = r f_in; dp1/dt = u - e_in, dp2/dt = e_out - Rb f_out.
TEST(BondGraphModulated, GyratorFollowsEachSignalSource) {
  for (const SignalCase& c : SignalCases()) {
    SCOPED_TRACE(c.name);
    BondGraph g("mgy");
    g.add_input("u").add_input("k");
    g.mse("src", Signal::input("u")).one("j1a").i("I1", kI1).fi("angle").mgy("mgy", c.signal).one("j1b")
        .i("I2", kI2).r("R", kRb);
    g.bond("b_src", "src", "j1a").bond("b_I1", "j1a", "I1").bond("b_angle", "j1a", "angle")
        .bond("b_in", "j1a", "mgy").bond("b_out", "mgy", "j1b").bond("b_I2", "j1b", "I2")
        .bond("b_R", "j1b", "R");
    CompiledBondGraph sys(g);
    std::vector<double> x(sys.state_size(), 0.0), xdot(sys.state_size());
    const std::size_t ip1 = sys.state_index("I1"), ip2 = sys.state_index("I2"), ia = sys.state_index("angle");
    for (const double t : {0.0, 0.4, 2.5}) {
      for (const double p1 : {-1.1, 0.6}) {
        const double u = 1.7, k = -0.45, angle = 0.3 + t, p2 = 0.8 - t;
        sys.set_input(sys.input_index("u"), u);
        sys.set_input(sys.input_index("k"), k);
        x[ip1] = p1;
        x[ip2] = p2;
        x[ia] = angle;
        sys.evaluate(t, x);
        sys.rhs(t, x, xdot);
        const double r = c.expected(t, u, k, p1, angle);
        const double f_in = p1 / kI1, f_out = p2 / kI2, e_in = r * f_out, e_out = r * f_in;
        const std::size_t in = sys.bond_index("b_in"), out = sys.bond_index("b_out");
        EXPECT_NEAR(sys.flow(in), f_in, 4 * kEps * std::abs(f_in));
        EXPECT_NEAR(sys.flow(out), f_out, 4 * kEps * std::abs(f_out));
        EXPECT_NEAR(sys.effort(in), e_in, 8 * kEps * std::abs(e_in));
        EXPECT_NEAR(sys.effort(out), e_out, 8 * kEps * std::abs(e_out));
        EXPECT_NEAR(xdot[ip1], u - e_in, 16 * kEps * (std::abs(u) + std::abs(e_in)));
        EXPECT_NEAR(xdot[ip2], e_out - kRb * f_out, 16 * kEps * (std::abs(e_out) + std::abs(kRb * f_out)));
      }
    }
  }
}

// Se(F) -> 1a -> MTF(n = 1 + t) -> 1b -> I(m). The inertia sets the flow, so the MTF runs in its
// "flow out" causality: f_in = f_out / n, e_out = e_in / n, and dp/dt = F / (1 + t):
// p(t) = F ln(1 + t). All the work done by the source is kinetic energy.
TEST(BondGraphModulated, TimeModulatedTransformerDrivesInertia) {
  const double force_n = 2.0, mass_kg = 1.5, t_end_s = 5.0;
  BondGraph g("mtf_time_inertia");
  g.se("push", force_n).one("j1a").mtf("lever", WithOffset(Signal::time(1.0), 1.0)).one("j1b").i("mass", mass_kg);
  g.bond("b_push", "push", "j1a").bond("b_in", "j1a", "lever").bond("b_out", "lever", "j1b")
      .bond("b_mass", "j1b", "mass");
  CompiledBondGraph sys(g);
  const SolverOptions options = TightSolver();
  const std::size_t ip = sys.state_index("mass"), is = sys.supplied_energy_index().value();
  const double p_amp = force_n * std::log1p(t_end_s), e_amp = p_amp * p_amp / (2 * mass_kg);
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  for (int k = 1; k <= 50; ++k) {
    const double t = t_end_s * k / 50;
    integrator.advance_to(t);
    const auto x = integrator.x();
    const double steps = static_cast<double>(integrator.stats().steps);
    EXPECT_NEAR(x[ip], force_n * std::log1p(t), steps * LocalTolerance(options, sys, ip, p_amp)) << "t=" << t;
    EXPECT_NEAR(x[is], x[ip] * x[ip] / (2 * mass_kg),
                steps * (LocalTolerance(options, sys, is, e_amp) +
                         p_amp / mass_kg * LocalTolerance(options, sys, ip, p_amp)))
        << "t=" << t;
  }
}

// Sf(f0) -> 1a -> MTF(n = 0.5 sin t + 1) -> 1b -> C: the capacitor receives n(t) f0, so
// q(t) = q0 + f0 (0.5 (1 - cos t) + t).
TEST(BondGraphModulated, TimeModulatedTransformerChargesCapacitor) {
  const double flow = 0.4, q0 = 0.2, t_end_s = 10.0;
  BondGraph g("mtf_time_cap");
  g.sf("pump", flow).one("j1a").mtf("mtf", WithOffset(WithFunction(Signal::time(0.5), Signal::Function::sin), 1.0))
      .one("j1b").c("cap", 0.5, q0);
  g.bond("b_pump", "pump", "j1a").bond("b_in", "j1a", "mtf").bond("b_out", "mtf", "j1b")
      .bond("b_cap", "j1b", "cap");
  CompiledBondGraph sys(g);
  const SolverOptions options = TightSolver();
  const std::size_t iq = sys.state_index("cap");
  const double q_amp = q0 + flow * (1.0 + t_end_s);
  Integrator integrator(sys, 0.0, sys.initial_state(), options);
  for (int k = 1; k <= 100; ++k) {
    const double t = t_end_s * k / 100;
    integrator.advance_to(t);
    const double steps = static_cast<double>(integrator.stats().steps);
    EXPECT_NEAR(integrator.x()[iq], q0 + flow * (0.5 * (1 - std::cos(t)) + t),
                steps * LocalTolerance(options, sys, iq, q_amp))
        << "t=" << t;
  }
}

// --- Energy over simulations --------------------------------------------------------------

// sum_i |dE/dx_i| * atol_i for the stored energy E = sum p^2/2I + q^2/2C: how much the absolute
// tolerances can move E in one step.
double EnergyAtolTerm(const CompiledBondGraph& sys, std::span<const double> x, double atol) {
  double sum = 0;
  for (const Element& e : sys.graph().elements()) {
    if (e.kind != ElementKind::I && e.kind != ElementKind::C) continue;
    const std::size_t k = sys.state_index(e.name);
    sum += std::abs(x[k] / e.value) * atol * sys.atol_scale(k);
  }
  return sum;
}

// A lossless oscillator keeps its energy: with no source and no resistor only the solver changes
// it. A step's local error rtol*|x_i| + atol_i moves E by at most sum |x_i/param| (rtol |x_i| +
// atol_i) = 2 rtol E + EnergyAtolTerm, and steps accumulate without cancellation at worst.
void ExpectEnergyKept(const BondGraph& g, double period_s, int periods) {
  CompiledBondGraph sys(g);
  const SolverOptions options = TightSolver();
  const std::vector<double> x0 = sys.initial_state();
  const double e0 = sys.stored_energy(x0);
  ASSERT_GT(e0, 0.0);
  const std::size_t is = sys.supplied_energy_index().value(), id = sys.dissipated_energy_index().value();
  Integrator integrator(sys, 0.0, x0, options);
  const int per_period = 8;
  double atol_term = EnergyAtolTerm(sys, x0, options.atol);
  for (int k = 1; k <= periods * per_period; ++k) {
    const double t = period_s * k / per_period;
    integrator.advance_to(t);
    const auto x = integrator.x();
    const double steps = static_cast<double>(integrator.stats().steps);
    atol_term = std::max(atol_term, EnergyAtolTerm(sys, x, options.atol));
    const double bound = steps * (2 * options.rtol * e0 + atol_term);
    EXPECT_NEAR(sys.stored_energy(x), e0, bound) << g.name() << " t=" << t;
    EXPECT_NEAR(x[is], 0.0, steps * options.atol * sys.atol_scale(is));
    EXPECT_NEAR(x[id], 0.0, steps * options.atol * sys.atol_scale(id));
  }
}

TEST(BondGraphEnergy, LosslessLcKeepsEnergyOverManyPeriods) {
  const double capacitance_f = 0.25, inductance_h = 1.0;  // w0 = 2 rad/s
  BondGraph g("lc");
  g.zero("node").c("cap", capacitance_f, 0.5).i("coil", inductance_h, 0.1);
  g.bond("b_cap", "node", "cap").bond("b_coil", "node", "coil");
  ExpectEnergyKept(g, 2 * std::numbers::pi * std::sqrt(inductance_h * capacitance_f), 40);
}

TEST(BondGraphEnergy, LosslessMassSpringKeepsEnergyOverManyPeriods) {
  const double mass_kg = 0.5, compliance_m_n = 0.5;  // w0 = 2 rad/s
  BondGraph g("mass_spring");
  g.one("velocity").i("mass", mass_kg, -0.3).c("spring", compliance_m_n, 0.2);
  g.bond("b_mass", "velocity", "mass").bond("b_spring", "velocity", "spring");
  ExpectEnergyKept(g, 2 * std::numbers::pi * std::sqrt(mass_kg * compliance_m_n), 40);
}

// A damped, sinusoidally driven mass-spring (MSe: F = 3 sin t) and the nonlinear graph: at every
// sample E(t) - E(0) = supplied(t) - dissipated(t), each term integrated by the solver. Per step the
// stored energy moves by at most 2 rtol E + EnergyAtolTerm (as above) and each energy state by
// rtol |state| + its atol; `magnitude` is the largest of E, |supplied|, |dissipated| seen so far
// (CVODE weighs its error by these same magnitudes).
struct EnergyTotals {
  double supplied_j = 0, dissipated_j = 0;
};
EnergyTotals ExpectEnergyBalance(CompiledBondGraph& sys, double t_end_s, int samples) {
  const SolverOptions options = TightSolver();
  const std::vector<double> x0 = sys.initial_state();
  const double e0 = sys.stored_energy(x0);
  const std::size_t is = sys.supplied_energy_index().value(), id = sys.dissipated_energy_index().value();
  Integrator integrator(sys, 0.0, x0, options);
  double dissipated_before = 0, magnitude = e0, atol_term = EnergyAtolTerm(sys, x0, options.atol);
  for (int k = 1; k <= samples; ++k) {
    const double t = t_end_s * k / samples;
    integrator.advance_to(t);
    const auto x = integrator.x();
    const double steps = static_cast<double>(integrator.stats().steps);
    const double stored = sys.stored_energy(x), supplied = x[is], dissipated = x[id];
    magnitude = std::max({magnitude, stored, std::abs(supplied), std::abs(dissipated)});
    atol_term = std::max(atol_term, EnergyAtolTerm(sys, x, options.atol));
    const double bound = steps * (4 * options.rtol * magnitude + atol_term +
                                  options.atol * (sys.atol_scale(is) + sys.atol_scale(id)));
    EXPECT_NEAR(stored - e0, supplied - dissipated, bound) << sys.graph().name() << " t=" << t;
    EXPECT_GE(dissipated, dissipated_before - bound) << "dissipation never runs backwards";
    dissipated_before = dissipated;
  }
  return {integrator.x()[is], integrator.x()[id]};
}

TEST(BondGraphEnergy, DrivenDampedMassSpringBalancesEnergy) {
  BondGraph g("driven_msd");
  Signal force = Signal::time(3.0);
  force.function = Signal::Function::sin;
  g.mse("force", force).one("velocity").i("mass", 2.0).c("spring", 0.02, 0.05).r("damper", 4.0);
  g.bond("b_force", "force", "velocity").bond("b_mass", "velocity", "mass")
      .bond("b_spring", "velocity", "spring").bond("b_damper", "velocity", "damper");
  CompiledBondGraph sys(g);
  const EnergyTotals totals = ExpectEnergyBalance(sys, 20.0, 100);
  // The run did exchange energy (E0 = 0.0625 J): the balance above is not 0 = 0.
  EXPECT_GT(totals.dissipated_j, 0.1);
  EXPECT_NE(totals.supplied_j, 0.0);
}

TEST(BondGraphEnergy, NonlinearGraphBalancesEnergy) {
  CompiledBondGraph sys(NonlinearGraph());
  sys.set_input(sys.input_index("u"), 1.0);
  const EnergyTotals totals = ExpectEnergyBalance(sys, 10.0, 100);
  EXPECT_GT(totals.supplied_j, 1.0);
  EXPECT_GT(totals.dissipated_j, 1.0);
}

}  // namespace
}  // namespace twomr::sim
