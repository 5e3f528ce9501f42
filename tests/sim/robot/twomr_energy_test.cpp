// docs/model.md "Properties", property 4: the energy balance E(t) - E(0) = supplied - dissipated, in torque
// and voltage drive, with the stored energy and both powers checked against the formulas of
// docs/model.md "States and energy" computed here from the observed flows:
//   E      = 1/2 m (vx^2 + vy^2) + 1/2 Iz omega^2 + sum 1/2 J_eq phidot_i^2 + sum 1/2 La i_i^2
//   P_in   = sum tau_i phidot_i (torque drive)  or  sum V_i i_i (voltage drive)
//   P_loss = sum (f_w,i s_w,i + f_r,i s_r,i + b_eq phidot_i^2 + Ra i_i^2)
//            + beta_x vx^2 + beta_y vy^2 + beta_w omega^2
// with J_eq = Jw + N^2 Jm, b_eq = N^2 Bm, s_r,i = u_i.v and the arctan friction laws of section 2.
//
// Tolerances.
// - E, P_in and P_loss are evaluations of closed formulas on one state: they may differ from the
//   model's own only by rounding, a few eps per term. We allow kFormulaFactor = 64 eps of the sum of
//   the terms' magnitudes (64 eps = 1.4e-14 relative), i.e. the same numbers up to round-off.
// - The balance compares E, computed from the integrated dynamic states, with the two integrated
//   energy states. Exactly, d/dt (E - S + D) = 0. Numerically each of E, S, D carries the global
//   error of CVODE's solution: per step each state is kept within ~rtol*|y| + atol_i, and the
//   runs are dissipative, so the global error is a modest multiple of that. E's error is at most
//   ~2 rtol E (E is quadratic in the states). We allow
//       |E - E0 - (S - D)| <= kBalanceFactor * (rtol * (E + S + D) + atol_energy)
//   with kBalanceFactor = 200 (as for the other whole-run comparisons) and atol_energy the absolute
//   tolerance the model gives its energy states. With rtol = 1e-8 that is 2e-6 of the energy that
//   went through the robot; a missing or mis-signed power term (e.g. the moving-frame gyrator
//   doing work, or one friction term left out of P_loss) breaks it by O(1).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace twomr::sim {
namespace {

using test::Case;
using test::CaseName;
using test::kSampleDt;
using test::Step;
using test::TightSolver;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kFormulaFactor = 64.0;
constexpr double kBalanceFactor = 200.0;

// A value with the sum of the magnitudes of its terms, the scale of its rounding error.
struct Sum {
  double value = 0;
  double magnitude = 0;
  void add(double term) {
    value += term;
    magnitude += std::abs(term);
  }
};

// docs/model.md "Geometry", from the wheel angles (not from any constant table of the code under test).
struct Geometry {
  std::array<std::array<double, 2>, 3> roller;  // u_i = (cos a_i, sin a_i)
  Geometry() {
    const std::array<double, 3> alpha_deg = {90.0, 210.0, 330.0};
    for (std::size_t i = 0; i < 3; ++i) {
      const double a = alpha_deg[i] * std::numbers::pi / 180.0;
      roller[i] = {std::cos(a), std::sin(a)};
    }
  }
};

double Friction(double mu, const RobotParams& p, double slip) {
  return mu * p.m * p.g / 3.0 * (2.0 / std::numbers::pi) * std::atan(p.k_slip * slip);
}

Sum StoredEnergy(const RobotParams& p, const RobotObservation& o) {
  const double J_eq = p.Jw + p.N * p.N * p.Jm;
  Sum e;
  e.add(0.5 * p.m * o.velocity[0] * o.velocity[0]);
  e.add(0.5 * p.m * o.velocity[1] * o.velocity[1]);
  e.add(0.5 * p.Iz * o.velocity[2] * o.velocity[2]);
  for (std::size_t i = 0; i < 3; ++i) {
    e.add(0.5 * J_eq * o.wheel_speed_rad_s[i] * o.wheel_speed_rad_s[i]);
    e.add(0.5 * p.La * o.current_A[i] * o.current_A[i]);
  }
  return e;
}

Sum SuppliedPower(Drive drive, const Vec3& input, const RobotObservation& o) {
  Sum s;
  for (std::size_t i = 0; i < 3; ++i) {
    s.add(input[i] * (drive == Drive::torque ? o.wheel_speed_rad_s[i] : o.current_A[i]));
  }
  return s;
}

Sum DissipatedPower(const RobotParams& p, const RobotObservation& o) {
  static const Geometry geometry;
  const double b_eq = p.N * p.N * p.Bm;
  const double vx = o.velocity[0], vy = o.velocity[1], omega = o.velocity[2];
  Sum d;
  for (std::size_t i = 0; i < 3; ++i) {
    const double s_w = o.slip_m_s[i];
    const double s_r = geometry.roller[i][0] * vx + geometry.roller[i][1] * vy;
    d.add(Friction(p.mu_w, p, s_w) * s_w);
    d.add(Friction(p.mu_r, p, s_r) * s_r);
    d.add(b_eq * o.wheel_speed_rad_s[i] * o.wheel_speed_rad_s[i]);
    d.add(p.Ra * o.current_A[i] * o.current_A[i]);
  }
  d.add(p.beta_x * vx * vx);
  d.add(p.beta_y * vy * vy);
  d.add(p.beta_w * omega * omega);
  return d;
}

class TwomrEnergy : public testing::TestWithParam<Case> {};

// Drives with a few steps (one of them between samples, one to zero input so that the robot
// coasts and only dissipation acts), checking the balance and the three formulas at every sample.
void CheckEnergy(ModelKind kind, Drive drive, const RobotParams& params, const std::vector<Step>& steps,
                 double duration_s) {
  auto robot = make_robot_model(kind, drive, params);
  const SolverOptions solver = TightSolver();
  double atol_energy = 0;  // the largest absolute tolerance of any state, the energy states' included
  for (std::size_t i = 0; i < robot->state_size(); ++i) {
    atol_energy = std::max(atol_energy, solver.atol * robot->atol_scale(i));
  }
  const std::vector<double> x0 = robot->initial_state(Pose{0.3, -0.2, 0.7});
  robot->set_input(steps.front().value);
  Integrator integrator(*robot, 0.0, x0, solver);
  const RobotObservation first = robot->observe(0.0, x0);
  EXPECT_EQ(first.energy.stored_J, 0.0);
  EXPECT_EQ(first.energy.supplied_J, 0.0);
  EXPECT_EQ(first.energy.dissipated_J, 0.0);

  std::size_t next = 1;
  double supplied_at_coast_start = -1;  // supplied energy when the input went to zero
  double worst_balance_ratio = 0;
  const auto samples = static_cast<int>(std::llround(duration_s / kSampleDt));
  for (int k = 1; k <= samples; ++k) {
    const double t = k * kSampleDt;
    while (next < steps.size() && steps[next].t_s <= t) {
      integrator.advance_to(steps[next].t_s);
      robot->set_input(steps[next].value);
      integrator.reinit();
      ++next;
    }
    integrator.advance_to(t);
    const RobotObservation o = robot->observe(t, integrator.x());
    const EnergyState& e = o.energy;

    const Sum stored = StoredEnergy(params, o);
    ASSERT_NEAR(e.stored_J, stored.value, kFormulaFactor * kEps * stored.magnitude) << "t = " << t;
    const Sum supplied = SuppliedPower(drive, robot->input(), o);
    ASSERT_NEAR(o.supplied_power_W, supplied.value, kFormulaFactor * kEps * supplied.magnitude) << "t = " << t;
    const Sum dissipated = DissipatedPower(params, o);
    ASSERT_NEAR(o.dissipated_power_W, dissipated.value, kFormulaFactor * kEps * dissipated.magnitude)
        << "t = " << t;
    ASSERT_GE(o.dissipated_power_W, 0.0) << "every resistor is passive";

    const double residual = e.stored_J - first.energy.stored_J - (e.supplied_J - e.dissipated_J);
    const double bound = kBalanceFactor * (solver.rtol * (e.stored_J + e.supplied_J + e.dissipated_J) + atol_energy);
    ASSERT_LE(std::abs(residual), bound) << "energy balance at t = " << t << ": E " << e.stored_J
                                         << ", supplied " << e.supplied_J << ", dissipated " << e.dissipated_J;
    worst_balance_ratio = std::max(worst_balance_ratio, std::abs(residual) / bound);

    // While the input is zero the sources do no work: the supplied energy stays put.
    const Vec3 input = robot->input();
    if (input == Vec3{0, 0, 0}) {
      if (supplied_at_coast_start < 0) supplied_at_coast_start = e.supplied_J;
      ASSERT_NEAR(e.supplied_J, supplied_at_coast_start, kBalanceFactor * (solver.rtol * e.supplied_J + atol_energy))
          << "t = " << t;
    }
  }
  const RobotObservation end = robot->observe(duration_s, integrator.x());
  // The run must have moved real energy through the robot, and coasted.
  EXPECT_GT(end.energy.supplied_J, 1.0);
  EXPECT_GT(end.energy.dissipated_J, 0.5);
  EXPECT_GE(supplied_at_coast_start, 0.0);
  testing::Test::RecordProperty("worst_balance_ratio", std::to_string(worst_balance_ratio));
}

double Magnitude(Drive drive) { return drive == Drive::torque ? 1.0 : 12.0; }

TEST_P(TwomrEnergy, BalanceHoldsAtEverySample) {
  const auto [kind, drive] = GetParam();
  const double u = Magnitude(drive);
  CheckEnergy(kind, drive, RobotParams{},
              {{0.0, {0.2 * u, 0.8 * u, -0.5 * u}},
               {0.6321, {-0.6 * u, 0.3 * u, 0.9 * u}},
               {1.2, {0.0, 0.0, 0.0}},
               {1.5507, {0.5 * u, 0.5 * u, 0.5 * u}}},
              2.0);
}

// Near the lossless limit: no viscous drag on the body, none on the motor shafts; all that is left
// to dissipate is the contact slip (and in voltage drive the armature resistance). The balance
// must then hold with the slip terms alone carrying the losses while the robot coasts.
TEST_P(TwomrEnergy, BalanceHoldsWithoutViscousLosses) {
  const auto [kind, drive] = GetParam();
  const double u = Magnitude(drive);
  RobotParams params;
  params.beta_x = params.beta_y = params.beta_w = 0.0;
  params.Bm = 0.0;
  CheckEnergy(kind, drive, params, {{0.0, {0.4 * u, -0.7 * u, 0.3 * u}}, {0.8333, {0.0, 0.0, 0.0}}}, 2.0);
}

INSTANTIATE_TEST_SUITE_P(Twomr, TwomrEnergy,
                         testing::Values(Case{ModelKind::bond_graph, Drive::torque},
                                         Case{ModelKind::bond_graph, Drive::voltage},
                                         Case{ModelKind::newton_euler, Drive::torque},
                                         Case{ModelKind::newton_euler, Drive::voltage}),
                         CaseName);

}  // namespace
}  // namespace twomr::sim
