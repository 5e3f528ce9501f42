// docs/model.md "Properties", property 1: the bond-graph TWOMR and the independent Newton-Euler TWOMR agree
// on pose, body velocity and wheel speeds at every sample of the run, in torque and voltage drive.
//
// Both robots run side by side in one Simulation (same commands, same sample clock), so each sample
// compares the two models at exactly the same time, after exactly the same input history,
// including commands that fall between samples (the Simulation stops there and re-inits CVODE).
//
// Tolerance. The two models integrate different state vectors (the bond graph: body-frame momenta
// and motor-shaft momenta; Newton-Euler: world-frame velocities and wheel speeds) with the same
// CVODE settings, so each carries its own global error and they are compared against each other.
// CVODE's local error test keeps every state within ~rtol*|y| + atol per step. These runs are
// dissipative (viscous drag, smoothed Coulomb friction with a positive slope), so local errors are
// damped rather than amplified, and the global error of each model stays a modest multiple of the
// local tolerance of the quantity's amplitude over the run ("scale": its largest |value| in either
// model). We allow
//     |BG - NE| <= kAgreementFactor * (rtol * scale + atol)
// with kAgreementFactor = 200: room for two independent global errors, each accumulated over a few
// hundred accepted steps and a few re-inits, yet with rtol = 1e-8 this is 2e-6 of the scale, far
// below the O(scale) difference any wrong sign, factor or missing term in either model produces
// (e.g. in the circle run the moving-frame term m*omega*v reaches ~10 N at omega = 5 rad/s and
// v = 0.2 m/s, as large as the wheels' friction forces, so a sign error there is an O(1) change).
#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {
namespace {

using test::TightSolver;

constexpr double kAgreementFactor = 200.0;

struct CommandSet {
  std::string name;
  Drive drive;
  std::vector<Command> commands;
  double duration_s;
};

// The nine compared series of a trajectory: pose, body velocity, wheel speeds.
std::array<const std::vector<double>*, 9> Series(const Trajectory& t) {
  return {&t.x_m, &t.y_m, &t.theta_rad, &t.vx_m_s, &t.vy_m_s, &t.omega_rad_s,
          &t.wheel_speed_rad_s[0], &t.wheel_speed_rad_s[1], &t.wheel_speed_rad_s[2]};
}
constexpr std::array<const char*, 9> kSeriesNames = {"X", "Y", "theta", "vx", "vy", "omega",
                                                     "phidot1", "phidot2", "phidot3"};
// Quantities whose errors are coupled share a scale: the two position coordinates (rotated into
// each other by theta), the two body velocities (coupled by the moving frame), the three wheel
// speeds (coupled through the body). A quantity that stays near zero while its partner is large,
// like the unpowered wheel's speed, then gets the error budget its coupling actually gives it.
constexpr std::array<int, 9> kScaleGroup = {0, 0, 1, 2, 2, 3, 4, 4, 4};

struct Comparison {
  std::array<double, 9> scale{};     // largest |value| over the run in either model, per group
  std::array<double, 9> max_diff{};  // largest |BG - NE| over the run
};

Comparison RunBothModels(const CommandSet& set, const SolverOptions& solver_options = TightSolver()) {
  SimulationConfig config;
  config.name = set.name;
  config.sample_dt_s = 0.01;
  config.solver = solver_options;
  for (ModelKind kind : {ModelKind::bond_graph, ModelKind::newton_euler}) {
    RobotSpec spec;
    spec.id = to_string(kind);
    spec.drive = set.drive;
    spec.model = kind;
    spec.commands = set.commands;
    config.robots.push_back(spec);
  }
  Simulation sim(config);
  sim.advance_to(set.duration_s);
  const Trajectory bg = sim.trajectory("bond-graph");
  const Trajectory ne = sim.trajectory("newton-euler");
  const auto samples = static_cast<std::size_t>(std::llround(set.duration_s / config.sample_dt_s)) + 1;
  EXPECT_EQ(bg.size(), samples);
  EXPECT_EQ(ne.size(), samples);
  EXPECT_EQ(bg.t_s, ne.t_s);

  Comparison c;
  const auto bg_series = Series(bg);
  const auto ne_series = Series(ne);
  std::array<double, 5> group_scale{};
  for (std::size_t q = 0; q < 9; ++q) {
    for (std::size_t k = 0; k < bg.size(); ++k) {
      const double a = (*bg_series[q])[k], b = (*ne_series[q])[k];
      group_scale[kScaleGroup[q]] = std::max({group_scale[kScaleGroup[q]], std::abs(a), std::abs(b)});
    }
  }
  // Every sample, not just the end: a difference that comes and goes must fail too.
  const SolverOptions& solver = config.solver;
  for (std::size_t q = 0; q < 9; ++q) {
    c.scale[q] = group_scale[kScaleGroup[q]];
    const double bound = kAgreementFactor * (solver.rtol * c.scale[q] + solver.atol);
    for (std::size_t k = 0; k < bg.size(); ++k) {
      const double a = (*bg_series[q])[k], b = (*ne_series[q])[k];
      const double diff = std::abs(a - b);
      c.max_diff[q] = std::max(c.max_diff[q], diff);
      if (diff > bound) {  // one report per quantity is enough
        ADD_FAILURE() << set.name << ": " << kSeriesNames[q] << " at t = " << bg.t_s[k]
                      << " s: bond graph " << a << ", Newton-Euler " << b << ", |diff| " << diff
                      << " > bound " << bound << " (scale " << c.scale[q] << ")";
        break;
      }
    }
  }

  // The end state: energy bookkeeping and armature currents agree too. The energy integrals are
  // integrated states like the others (Newton-Euler scales their atol by 1e3; allow for it).
  const RobotObservation obs_bg = sim.state("bond-graph").obs;
  const RobotObservation obs_ne = sim.state("newton-euler").obs;
  const double energy_scale = std::max(obs_bg.energy.supplied_J, obs_ne.energy.supplied_J);
  const double energy_bound = kAgreementFactor * (solver.rtol * energy_scale + 1e3 * solver.atol);
  EXPECT_NEAR(obs_bg.energy.stored_J, obs_ne.energy.stored_J, energy_bound) << set.name;
  EXPECT_NEAR(obs_bg.energy.supplied_J, obs_ne.energy.supplied_J, energy_bound) << set.name;
  EXPECT_NEAR(obs_bg.energy.dissipated_J, obs_ne.energy.dissipated_J, energy_bound) << set.name;
  double current_scale = 0;
  for (std::size_t w = 0; w < 3; ++w) {
    current_scale = std::max({current_scale, std::abs(obs_bg.current_A[w]), std::abs(obs_ne.current_A[w])});
  }
  for (std::size_t w = 0; w < 3; ++w) {
    EXPECT_NEAR(obs_bg.current_A[w], obs_ne.current_A[w],
                kAgreementFactor * (solver.rtol * current_scale + solver.atol))
        << set.name << ": current of wheel " << w + 1;
  }
  return c;
}

// The runs must move the robot: a comparison of two robots at rest proves nothing.
void ExpectRobotMoved(const Comparison& c, const std::string& name) {
  EXPECT_GT(std::hypot(c.scale[0], c.scale[1]), 0.05) << name << ": the robot barely moved";
  EXPECT_GT(std::max({c.scale[6], c.scale[7], c.scale[8]}), 1.0) << name << ": the wheels barely turned";
}

TEST(TwomrAgreement, PaperStraightLine) {
  const CommandSet set{"straight", Drive::torque, {{0.0, {0.0, 1.0, -1.0}}}, 2.0};
  ExpectRobotMoved(RunBothModels(set), set.name);
}

TEST(TwomrAgreement, PaperCircle) {
  const CommandSet set{"circle", Drive::torque, {{0.0, {0.0, 1.0, 1.0}}}, 2.0};
  const Comparison c = RunBothModels(set);
  ExpectRobotMoved(c, set.name);
  EXPECT_GT(c.scale[2], 1.0) << "the circle should turn the robot by more than a radian";
}

// Torque steps at sample and non-sample times, with a reversal and a pure spin: the slip changes
// sign, so the friction laws are exercised on both branches.
TEST(TwomrAgreement, TorqueStepsMidRun) {
  const CommandSet set{"torque-steps",
                       Drive::torque,
                       {{0.0, {0.3, -0.6, 0.2}},
                        {0.4137, {-0.5, 0.5, 0.5}},
                        {0.9, {0.0, 0.0, 0.0}},
                        {1.2555, {0.4, 0.4, 0.4}},
                        {1.6071, {-0.2, 0.8, -0.7}}},
                       2.0};
  ExpectRobotMoved(RunBothModels(set), set.name);
}

// Small torques: the wheels stay near rolling and the slip sits in the steep, linear part of the
// arctan law, the stiff regime in which a wrong Jacobian or sign shows most.
TEST(TwomrAgreement, SmallTorquesNearRolling) {
  const CommandSet set{"small-torque",
                       Drive::torque,
                       {{0.0, {0.1, 0.25, -0.2}}, {0.7333, {-0.2, 0.1, 0.25}}, {1.5, {0.1, 0.1, 0.1}}},
                       2.5};
  ExpectRobotMoved(RunBothModels(set), set.name);
}

TEST(TwomrAgreement, VoltageSteps) {
  const CommandSet set{"voltage-steps",
                       Drive::voltage,
                       {{0.0, {0.0, 12.0, -12.0}},
                        {0.35, {6.0, 6.0, 6.0}},
                        {0.8123, {-12.0, 4.0, 9.0}},
                        {1.4449, {0.0, 0.0, 0.0}}},
                       2.0};
  ExpectRobotMoved(RunBothModels(set), set.name);
}

TEST(TwomrAgreement, VoltageCircleThenReverse) {
  const CommandSet set{"voltage-circle",
                       Drive::voltage,
                       {{0.0, {0.0, 10.0, 10.0}}, {1.0071, {0.0, -10.0, -10.0}}, {1.7, {3.0, -8.0, 2.0}}},
                       2.4};
  ExpectRobotMoved(RunBothModels(set), set.name);
}

// The residual difference is solver error, not a small modelling difference hiding under the
// bound: tightening the tolerances by 10^3 must shrink it by well over 10 (CVODE's error is roughly
// proportional to the tolerance; we ask for a factor 30 of the ideal 1000), while a genuine
// difference between the models would not shrink at all.
TEST(TwomrAgreement, DifferenceShrinksWithTheTolerance) {
  const CommandSet set{"converge",
                       Drive::torque,
                       {{0.0, {0.3, -0.6, 0.2}}, {0.4137, {-0.5, 0.5, 0.5}}, {0.9, {0.0, 1.0, 1.0}}},
                       1.5};
  SolverOptions loose;
  loose.rtol = 1e-6;
  loose.atol = 1e-8;
  SolverOptions tight;
  tight.rtol = 1e-9;
  tight.atol = 1e-11;
  const Comparison a = RunBothModels(set, loose);
  const Comparison b = RunBothModels(set, tight);
  for (std::size_t q = 0; q < 9; ++q) {
    EXPECT_GT(a.max_diff[q], 30 * b.max_diff[q]) << kSeriesNames[q];
  }
}

}  // namespace
}  // namespace twomr::sim
