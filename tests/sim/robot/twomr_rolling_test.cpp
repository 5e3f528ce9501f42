// docs/model.md "Properties", property 5: with high wheel friction and small torques the wheels roll
// without slip, and the body velocity equals the inverse kinematics of the rim speeds (the paper's
// J, docs/model.md "Geometry"):
//     [vx vy omega]^T = J * rw * [phidot1 phidot2 phidot3]^T,
//     J = [[-2/3, 1/3, 1/3], [0, -1/sqrt3, 1/sqrt3], [1/(3L), 1/(3L), 1/(3L)]].
//
// Tolerance, from the friction law rather than from the solver. Since s_w = A v - rw phidot
// (A = J^-1 is the forward kinematic matrix), v - J rw phidot = J s_w holds exactly for any state,
// the integrator's included: the property is that the slip stays small. A contact transmits a force
// f_w = mu_w N (2/pi) atan(k s_w), so it carries the force f with a slip
//     s_w = tan(pi/2 * |f| / (mu_w N)) / k   (~ |f| / (mu_w N (2/pi) k) when |f| << mu_w N).
// While the wheels roll, the contact forces are the wheel-shaft torques redistributed through the
// wheels' and body's inertia and opposed by the viscous terms; their magnitude stays below
// |tau|_2 / rw, and we allow twice that, F_max = 2 |tau|_2 / rw (in voltage drive with the stall
// torque N kt V / Ra as |tau|). Hence the bound s_max on every |s_w,i| and, row by row,
// |(v - J rw phidot)_j| <= sum_i |J_ji| s_max. With mu_w = 50 that is ~1e-4 of the rim speeds
// reached. The same commands with the paper's mu_w = 0.26 slip a hundred times more, which shows
// that the bound tests the friction, not a vacuous inequality.
//
// Two friction settings: mu_w = mu_r = 50 (both large: the rollers then resist any translation,
// since the u_i span the plane, so the robot mostly spins) and mu_w = 50 with the paper's free
// rollers (mu_r = 0.09, so the robot also translates and every row of J is exercised).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"

namespace twomr::sim {
namespace {

using test::Step;
using test::TightSolver;

constexpr double kHighFriction = 50.0;

struct RunResult {
  double max_slip_m_s = 0;        // largest |s_w,i| over the run
  double max_rim_speed_m_s = 0;   // largest |rw phidot_i|
  double max_body_speed_m_s = 0;  // largest |(vx, vy)|
  double max_omega_rad_s = 0;
  std::array<double, 3> max_kinematic_error{};  // largest |(v - J rw phidot)_j|, j = vx, vy, omega
};

RunResult Simulate(ModelKind kind, Drive drive, const RobotParams& params, const std::vector<Step>& steps,
                   double duration_s) {
  auto robot = make_robot_model(kind, drive, params);
  const std::vector<double> x0 = robot->initial_state(Pose{0, 0, 0});
  robot->set_input(steps.front().value);
  Integrator integrator(*robot, 0.0, x0, TightSolver());
  const double s3 = std::sqrt(3.0), L = params.L;
  const double J[3][3] = {{-2.0 / 3, 1.0 / 3, 1.0 / 3}, {0.0, -1.0 / s3, 1.0 / s3}, {1 / (3 * L), 1 / (3 * L), 1 / (3 * L)}};
  RunResult r;
  test::RunSampled(*robot, integrator, steps, 1, duration_s, [&](double t, const auto& x) {
    const RobotObservation o = robot->observe(t, x);
    for (std::size_t i = 0; i < 3; ++i) {
      r.max_slip_m_s = std::max(r.max_slip_m_s, std::abs(o.slip_m_s[i]));
      r.max_rim_speed_m_s = std::max(r.max_rim_speed_m_s, std::abs(params.rw * o.wheel_speed_rad_s[i]));
    }
    for (std::size_t j = 0; j < 3; ++j) {
      double inverse_kinematics = 0;
      for (std::size_t i = 0; i < 3; ++i) inverse_kinematics += J[j][i] * params.rw * o.wheel_speed_rad_s[i];
      r.max_kinematic_error[j] = std::max(r.max_kinematic_error[j], std::abs(o.velocity[j] - inverse_kinematics));
    }
    r.max_body_speed_m_s = std::max(r.max_body_speed_m_s, std::hypot(o.velocity[0], o.velocity[1]));
    r.max_omega_rad_s = std::max(r.max_omega_rad_s, std::abs(o.velocity[2]));
  });
  return r;
}

// The slip that carries the largest contact force the commands can ask for (see the banner).
double SlipBound(Drive drive, const RobotParams& p, const std::vector<Step>& steps) {
  double tau_norm = 0;
  for (const Step& s : steps) {
    const double to_torque = drive == Drive::torque ? 1.0 : p.N * p.kt / p.Ra;  // stall torque per volt
    tau_norm = std::max(tau_norm, to_torque * std::hypot(s.value[0], s.value[1], s.value[2]));
  }
  const double max_force_N = 2.0 * tau_norm / p.rw;
  const double saturation_N = p.mu_w * p.m * p.g / 3.0;
  EXPECT_LT(max_force_N, 0.5 * saturation_N) << "the commands are not small for this friction";
  return std::tan(std::numbers::pi / 2 * max_force_N / saturation_N) / p.k_slip;
}

struct Case {
  ModelKind kind;
  Drive drive;
  double mu_r;
};
std::string CaseName(const testing::TestParamInfo<Case>& info) {
  std::string name = to_string(info.param.kind) + "_" + to_string(info.param.drive) +
                     (info.param.mu_r == kHighFriction ? "_sticky_rollers" : "_free_rollers");
  std::replace(name.begin(), name.end(), '-', '_');
  return name;
}

class TwomrRolling : public testing::TestWithParam<Case> {};

TEST_P(TwomrRolling, BodyVelocityIsInverseKinematicsOfRimSpeeds) {
  const Case c = GetParam();
  // Small commands (0.1-0.3 N m, or 0.5-1.2 V) that change twice, once between samples; in both
  // drives they translate and turn the robot.
  const double u = c.drive == Drive::torque ? 0.3 : 1.2;
  const std::vector<Step> steps = {{0.0, {0.2 * u, 1.0 * u, -0.6 * u}},
                                   {0.4071, {-0.8 * u, 0.4 * u, 0.5 * u}},
                                   {0.9, {0.3 * u, 0.3 * u, 0.9 * u}}};
  const double duration_s = 1.5;
  RobotParams params;
  params.mu_w = kHighFriction;
  params.mu_r = c.mu_r;
  const double s_max = SlipBound(c.drive, params, steps);
  const RunResult r = Simulate(c.kind, c.drive, params, steps, duration_s);

  EXPECT_LE(r.max_slip_m_s, s_max);
  const double L = params.L;
  const std::array<double, 3> row_sum = {4.0 / 3, 2.0 / std::sqrt(3.0), 1.0 / L};  // sum_i |J_ji|
  const std::array<const char*, 3> names = {"vx", "vy", "omega"};
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_LE(r.max_kinematic_error[j], row_sum[j] * s_max) << names[j];
  }
  // Not vacuous: the wheels turn far faster than the slip allowed, and the robot moves.
  EXPECT_GT(r.max_rim_speed_m_s, 100 * s_max);
  EXPECT_GT(r.max_omega_rad_s, 0.1);
  if (c.mu_r != kHighFriction) {
    EXPECT_GT(r.max_body_speed_m_s, 0.02);
  }

  // The same commands with the paper's friction: the wheels slip far beyond s_max.
  const RunResult slipping = Simulate(c.kind, c.drive, RobotParams{}, steps, duration_s);
  EXPECT_GT(slipping.max_slip_m_s, 100 * s_max);
}

INSTANTIATE_TEST_SUITE_P(Twomr, TwomrRolling,
                         testing::Values(Case{ModelKind::bond_graph, Drive::torque, 0.09},
                                         Case{ModelKind::bond_graph, Drive::torque, kHighFriction},
                                         Case{ModelKind::bond_graph, Drive::voltage, 0.09},
                                         Case{ModelKind::bond_graph, Drive::voltage, kHighFriction},
                                         Case{ModelKind::newton_euler, Drive::torque, 0.09},
                                         Case{ModelKind::newton_euler, Drive::voltage, 0.09}),
                         CaseName);

}  // namespace
}  // namespace twomr::sim
