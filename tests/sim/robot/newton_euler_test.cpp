// The Newton-Euler TWOMR on its own: docs/model.md "Properties", energy at known states, and its
// analytic Jacobian against central differences.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "twomr/robot/robot.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {
namespace {

constexpr double kRtol = 1e-6;

Simulation one_robot(Drive drive, std::vector<Command> commands, std::map<std::string, double> params = {},
                     double rtol = kRtol) {
  SimulationConfig config;
  config.solver.rtol = rtol;
  RobotSpec robot;
  robot.id = "ne";
  robot.model = ModelKind::newton_euler;
  robot.drive = drive;
  robot.params = std::move(params);
  robot.commands = std::move(commands);
  config.robots.push_back(robot);
  return Simulation(config);
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

// Drive strength per drive: 1 N m of wheel torque, or 12 V of armature voltage.
double unit(Drive drive) { return drive == Drive::torque ? 1.0 : 12.0; }

class PerDrive : public ::testing::TestWithParam<Drive> {};
INSTANTIATE_TEST_SUITE_P(Drives, PerDrive, ::testing::Values(Drive::torque, Drive::voltage),
                         [](const auto& info) { return to_string(info.param); });

TEST_P(PerDrive, StraightLineKeepsHeadingAndWheelOneAtRoundOff) {
  const Drive drive = GetParam();
  const double u = unit(drive);
  Simulation sim = one_robot(drive, {{0.0, {0, u, -u}}});
  sim.advance_to(2.0);
  const Trajectory tr = sim.trajectory("ne");
  ASSERT_EQ(tr.size(), 201u);
  const double travel = max_abs(tr.y_m);
  const double wheel_scale = max_abs(tr.wheel_speed_rad_s[1]);
  EXPECT_GT(travel, 1.0);  // it does move: over a metre along body y in 2 s
  EXPECT_LT(tr.y_m.back(), -1.0);  // towards body -y (docs/model.md "Experiments")
  EXPECT_LE(max_abs(tr.theta_rad), 1e-12);
  EXPECT_LE(max_abs(tr.x_m), 1e-12 * travel);  // lateral drift
  EXPECT_LE(max_abs(tr.omega_rad_s), 1e-12);
  EXPECT_LE(max_abs(tr.wheel_speed_rad_s[0]), 1e-12 * wheel_scale);  // wheel 1 stays at rest
  // Wheels 2 and 3 turn opposite ways at the same speed.
  for (std::size_t i = 0; i < tr.size(); ++i) {
    EXPECT_NEAR(tr.wheel_speed_rad_s[1][i], -tr.wheel_speed_rad_s[2][i], 1e-12 * wheel_scale);
  }
}

TEST(NewtonEuler, CircleSpinsUpWheelOneAndCurvesOneWay) {
  Simulation sim = one_robot(Drive::torque, {{0.0, {0, 1, 1}}});
  sim.advance_to(2.0);
  const Trajectory tr = sim.trajectory("ne");
  // Friction drives the unpowered wheel: compare with the straight line, where it stays at 1e-13.
  EXPECT_GT(max_abs(tr.wheel_speed_rad_s[0]), 1.0);
  std::size_t left = 0, right = 0;
  for (std::size_t i = 1; i + 1 < tr.size(); ++i) {
    const double ax = tr.x_m[i] - tr.x_m[i - 1], ay = tr.y_m[i] - tr.y_m[i - 1];
    const double bx = tr.x_m[i + 1] - tr.x_m[i], by = tr.y_m[i + 1] - tr.y_m[i];
    (ax * by - ay * bx > 0 ? left : right) += 1;
  }
  EXPECT_EQ(right, 0u) << "the path must curve with a constant sense";
  EXPECT_GT(left, 190u);
  for (std::size_t i = 1; i < tr.size(); ++i) EXPECT_GT(tr.omega_rad_s[i], 0.0) << tr.t_s[i];
}

TEST_P(PerDrive, EnergyBalanceHoldsWithinSolverTolerance) {
  const Drive drive = GetParam();
  const double u = unit(drive);
  // Changing inputs, all dissipation mechanisms active, a turn and a reversal.
  Simulation sim = one_robot(drive, {{0.0, {0.2 * u, u, -0.5 * u}}, {0.6, {u, u, u}}, {1.3, {-u, 0.3 * u, 0}}},
                             {{"beta_x", 0.7}, {"beta_y", 2.5}});
  const double e0 = sim.state("ne").obs.energy.stored_J;
  EXPECT_EQ(e0, 0.0);
  for (int k = 1; k <= 20; ++k) {
    sim.advance_to(0.1 * k);
    const EnergyState e = sim.state("ne").obs.energy;
    ASSERT_GT(e.supplied_J, 0.0);
    ASSERT_GT(e.dissipated_J, 0.0);
    // Each of the three terms is integrated to about rtol relative; allow a decade of global growth.
    const double tolerance = 10 * kRtol * (e.supplied_J + e.dissipated_J);
    EXPECT_NEAR(e.stored_J - e0, e.supplied_J - e.dissipated_J, tolerance) << "t = " << 0.1 * k;
  }
}

TEST_P(PerDrive, HighFrictionRollsWithoutSlipAndFollowsInverseKinematics) {
  const Drive drive = GetParam();
  const double u = unit(drive) * (drive == Drive::torque ? 1.0 : 0.2);
  const RobotParams paper = preset("paper");
  // Inverse kinematics of the rim speeds (docs/model.md "Geometry").
  auto deviation = [&](const RobotObservation& o) {
    const double v1 = paper.rw * o.wheel_speed_rad_s[0], v2 = paper.rw * o.wheel_speed_rad_s[1],
                 v3 = paper.rw * o.wheel_speed_rad_s[2];
    const double vx = -2.0 / 3 * v1 + v2 / 3 + v3 / 3;
    const double vy = (-v2 + v3) / std::sqrt(3.0);
    const double omega = (v1 + v2 + v3) / (3 * paper.L);
    const double speed = std::hypot(o.velocity[0], o.velocity[1]) + paper.L * std::abs(o.velocity[2]);
    const double error = std::hypot(vx - o.velocity[0], vy - o.velocity[1]) + paper.L * std::abs(omega - o.velocity[2]);
    return error / speed;
  };
  auto worst = [&](std::map<std::string, double> params) {
    Simulation sim = one_robot(drive, {{0.0, {0.05 * u, 0.1 * u, -0.02 * u}}}, params);
    double result = 0;
    for (int k = 1; k <= 10; ++k) {
      sim.advance_to(0.2 * k);
      result = std::max(result, deviation(sim.state("ne").obs));
    }
    return result;
  };
  // A sharp, strong friction law: slip ~ force / (mu_w N k) is tiny, so v = J * rim speeds.
  EXPECT_LT(worst({{"mu_w", 5.0}, {"k_slip", 1e5}}), 1e-3);
  // The same run on the paper's friction slips visibly: the check above can tell the difference.
  EXPECT_GT(worst({}), 1e-2);
}

TEST_P(PerDrive, MirroredCommandsGiveMirroredPaths) {
  const Drive drive = GetParam();
  const double u = unit(drive);
  const Vec3 command{0.3 * u, 0.8 * u, -0.2 * u};
  const Vec3 mirrored{-command[0], -command[2], -command[1]};  // docs/model.md "Properties", property 6
  Simulation a = one_robot(drive, {{0.0, command}});
  Simulation b = one_robot(drive, {{0.0, mirrored}});
  a.advance_to(2.0);
  b.advance_to(2.0);
  const Trajectory ta = a.trajectory("ne"), tb = b.trajectory("ne");
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_GT(max_abs(ta.x_m), 0.1);  // a genuinely two-dimensional path
  EXPECT_GT(max_abs(ta.theta_rad), 0.5);
  auto tol = [](double value) { return 100 * kRtol * std::max(1.0, std::abs(value)); };
  for (std::size_t i = 0; i < ta.size(); ++i) {
    EXPECT_NEAR(ta.x_m[i], -tb.x_m[i], tol(ta.x_m[i])) << ta.t_s[i];
    EXPECT_NEAR(ta.y_m[i], tb.y_m[i], tol(ta.y_m[i])) << ta.t_s[i];
    EXPECT_NEAR(ta.theta_rad[i], -tb.theta_rad[i], tol(ta.theta_rad[i])) << ta.t_s[i];
    EXPECT_NEAR(ta.wheel_speed_rad_s[0][i], -tb.wheel_speed_rad_s[0][i], tol(ta.wheel_speed_rad_s[0][i]));
    EXPECT_NEAR(ta.wheel_speed_rad_s[1][i], -tb.wheel_speed_rad_s[2][i], tol(ta.wheel_speed_rad_s[1][i]));
  }
}

TEST_P(PerDrive, ObservationAtAKnownState) {
  const Drive drive = GetParam();
  const RobotParams p = preset("paper");
  auto model = make_robot_model(ModelKind::newton_euler, drive, p);
  EXPECT_EQ(model->kind(), ModelKind::newton_euler);
  EXPECT_EQ(model->drive(), drive);
  const std::size_t n = model->state_size();
  EXPECT_EQ(n, drive == Drive::torque ? 11u : 14u);
  EXPECT_EQ(model->state_names().size(), n);

  std::vector<double> x = model->initial_state({1.0, 2.0, M_PI / 2});
  EXPECT_EQ(x[0], 1.0);
  EXPECT_EQ(x[1], 2.0);
  // Moving along world +Y while facing +Y is body +x at 1 m/s; spinning at 2 rad/s; wheels at rest.
  x[4] = 1.0;
  x[5] = 2.0;
  x[6] = 10.0;
  if (drive == Drive::voltage) x[9] = 0.5;
  const RobotObservation o = model->observe(0.0, x);
  EXPECT_NEAR(o.velocity[0], 1.0, 1e-15);
  EXPECT_NEAR(o.velocity[1], 0.0, 1e-15);
  EXPECT_EQ(o.velocity[2], 2.0);
  // s_w,1 = d_1 . v + L omega - rw phidot_1 = -1 + 0.1 - 0.4.
  EXPECT_NEAR(o.slip_m_s[0], -1.0 + p.L * 2.0 - p.rw * 10.0, 1e-15);
  const double J_eq = p.Jw + p.N * p.N * p.Jm;
  double expected = 0.5 * p.m * 1.0 + 0.5 * p.Iz * 4.0 + 0.5 * J_eq * 100.0;
  if (drive == Drive::voltage) expected += 0.5 * p.La * 0.25;
  EXPECT_NEAR(o.energy.stored_J, expected, 1e-12 * expected);
  EXPECT_EQ(o.current_A[0], drive == Drive::voltage ? 0.5 : 0.0);
}

// Deterministic states exercising every term: large slips (saturated friction) and slips of order
// 1/k_slip, where the smoothed Coulomb law is steepest.
std::vector<std::vector<double>> probe_states(std::size_t n, Drive drive) {
  std::vector<std::vector<double>> states;
  for (int variant = 0; variant < 6; ++variant) {
    std::vector<double> x(n);
    const double scale = variant < 3 ? 1.0 : 1e-3;  // 1e-3 m/s ~ 1 / k_slip
    for (std::size_t i = 0; i < n; ++i) x[i] = std::sin(1.3 * static_cast<double>(i) + variant);
    x[2] = 0.4 + 1.7 * variant;                            // heading
    for (std::size_t i = 3; i < 6; ++i) x[i] *= scale;     // body motion
    for (std::size_t i = 6; i < 9; ++i) x[i] *= scale * 25;  // rim speeds of the same order
    if (drive == Drive::voltage) {
      for (std::size_t i = 9; i < 12; ++i) x[i] *= 2;
    }
    states.push_back(x);
  }
  return states;
}

TEST_P(PerDrive, AnalyticJacobianMatchesCentralDifferences) {
  const Drive drive = GetParam();
  // Anisotropic drag, so that the cross terms of R diag(beta) R^T do not vanish.
  RobotParams params = preset("paper");
  params.beta_x = 0.7;
  params.beta_y = 2.5;
  params.beta_w = 0.3;
  auto model = make_robot_model(ModelKind::newton_euler, drive, params);
  ASSERT_TRUE(model->has_jacobian());
  model->set_input({0.3 * unit(drive), -0.5 * unit(drive), 0.8 * unit(drive)});
  const std::size_t n = model->state_size();
  for (const auto& x : probe_states(n, drive)) {
    std::vector<double> jac(n * n), plus(n), minus(n);
    model->jacobian(0.0, x, jac);
    for (std::size_t col = 0; col < n; ++col) {
      // Step small against the friction law's scale 1/k_slip = 1e-3 m/s.
      const double h = 1e-7 * std::max(1.0, std::abs(x[col]));
      std::vector<double> xp = x, xm = x;
      xp[col] += h;
      xm[col] -= h;
      model->rhs(0.0, xp, plus);
      model->rhs(0.0, xm, minus);
      for (std::size_t row = 0; row < n; ++row) {
        const double fd = (plus[row] - minus[row]) / (2 * h);
        const double analytic = jac[col * n + row];
        EXPECT_NEAR(analytic, fd, 1e-5 * std::max(1.0, std::abs(fd)))
            << "d f[" << row << "] / d x[" << col << "]";
      }
    }
  }
}

TEST(NewtonEuler, AnalyticJacobianRunMatchesDifferenceQuotientRun) {
  auto final_state = [](bool analytic) {
    SimulationConfig config;
    config.solver.analytic_jacobian = analytic;
    config.solver.rtol = 1e-8;
    RobotSpec robot;
    robot.id = "ne";
    robot.model = ModelKind::newton_euler;
    robot.commands = {{0.0, {0, 1, 1}}};
    config.robots.push_back(robot);
    Simulation sim(config);
    sim.advance_to(1.0);
    return sim.state("ne").obs;
  };
  const RobotObservation a = final_state(true), b = final_state(false);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_NEAR(a.pose[k], b.pose[k], 1e-5 * std::max(1.0, std::abs(a.pose[k])));
    EXPECT_NEAR(a.wheel_speed_rad_s[k], b.wheel_speed_rad_s[k], 1e-5 * std::max(1.0, std::abs(a.wheel_speed_rad_s[k])));
  }
}

}  // namespace
}  // namespace twomr::sim
