// The paper's open-loop experiments (docs/model.md "Experiments") as properties of the simulated robot:
//   2. straight line: wheels 2, 3 at +1/-1 N m, wheel 1 unpowered -> the robot moves along body -y,
//      theta and the lateral drift stay at round-off level, wheel 1 stays at rest;
//   3. circle: wheels 2, 3 both at +1 N m -> wheel 1 is spun up by friction, the path curves with
//      one constant sense;
//   6. mirror symmetry: (t1, t2, t3) and (-t1, -t3, -t2) from pose 0 give X -> -X, Y -> Y,
//      theta -> -theta.
// Checked on the bond-graph robot, and on the Newton-Euler robot as well (both must show them),
// in torque drive and, where the experiment has a voltage analogue, in voltage drive.
//
// Two kinds of tolerance appear here.
// - Round-off level. In the straight line, X, theta, vx, omega and wheel 1's speed are exactly zero
//   in exact arithmetic: the command is its own mirror image. In floating point they are fed only
//   by rounding (a few eps of the forces per evaluation; the geometry constants such as sqrt(3)/2
//   are the same double for both wheels, so most of it cancels) and are integrated over the run's
//   ~10^3 steps. We allow kRoundOffFactor = 1e4 eps of the quantity's natural scale (2.2e-12
//   relative): 4500 times below the solver's rtol = 1e-8, so what is tested is that the zero is
//   structural, not merely that it is within the solver's tolerance.
// - Solver tolerance. The mirrored run is a second integration; its steps see the same WRMS error
//   norm (which is invariant under the mirror's sign flips and wheel permutation), but rounding
//   differs, so step decisions can differ and each run carries its own global error. As in
//   twomr_agreement_test: kSolverFactor = 200 local tolerances rtol*scale + atol.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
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
constexpr double kRoundOffFactor = 1e4;
constexpr double kSolverFactor = 200.0;

// Integrates sample by sample (advance_to(k * dt)), stopping at each command time to set the input
// and restart the multistep history, and observes the robot at every sample (k = 0 included).
std::vector<RobotObservation> Simulate(ModelKind kind, Drive drive, const std::vector<Step>& steps,
                                  double duration_s, const RobotParams& params = RobotParams{}) {
  auto robot = make_robot_model(kind, drive, params);
  const std::vector<double> x0 = robot->initial_state(Pose{0, 0, 0});
  std::size_t next = 0;
  while (next < steps.size() && steps[next].t_s <= 0) robot->set_input(steps[next++].value);
  Integrator integrator(*robot, 0.0, x0, TightSolver());
  std::vector<RobotObservation> out{robot->observe(0.0, x0)};
  test::RunSampled(*robot, integrator, steps, next, duration_s,
                   [&](double t, const auto& x) { out.push_back(robot->observe(t, x)); });
  return out;
}

double MaxAbs(const std::vector<RobotObservation>& run, double (*get)(const RobotObservation&)) {
  double m = 0;
  for (const RobotObservation& o : run) m = std::max(m, std::abs(get(o)));
  return m;
}


// The paper's commands are torques; in voltage drive the same pattern of armature voltages
// (12 V gives a comparable wheel torque at stall: N kt Ra^-1 12 V = 5.9 N m).
double Magnitude(Drive drive) { return drive == Drive::torque ? 1.0 : 12.0; }

class TwomrExperiments : public testing::TestWithParam<Case> {};

TEST_P(TwomrExperiments, StraightLineKeepsHeadingAndLeavesWheel1AtRest) {
  const auto [kind, drive] = GetParam();
  const double u = Magnitude(drive);
  const auto run = Simulate(kind, drive, {{0.0, {0.0, u, -u}}}, 2.0);

  const double y_scale = MaxAbs(run, [](const RobotObservation& o) { return o.pose[1]; });
  const double vy_scale = MaxAbs(run, [](const RobotObservation& o) { return o.velocity[1]; });
  const double wheel_scale = MaxAbs(run, [](const RobotObservation& o) { return o.wheel_speed_rad_s[1]; });
  const double L = RobotParams{}.L;
  ASSERT_GT(y_scale, 0.1) << "the straight-line run must actually travel";
  // Natural scales of the quantities that must stay zero: theta and omega are measured against the
  // rotation that the travelled distance (or speed) would give at the wheel distance L.
  const double bound_X = kRoundOffFactor * kEps * y_scale;
  const double bound_theta = kRoundOffFactor * kEps * y_scale / L;
  const double bound_vx = kRoundOffFactor * kEps * vy_scale;
  const double bound_omega = kRoundOffFactor * kEps * vy_scale / L;
  const double bound_wheel1 = kRoundOffFactor * kEps * wheel_scale;

  for (std::size_t k = 0; k < run.size(); ++k) {
    const RobotObservation& o = run[k];
    const double t = k * kSampleDt;
    ASSERT_LE(std::abs(o.pose[0]), bound_X) << "lateral drift X at t = " << t;
    ASSERT_LE(std::abs(o.pose[2]), bound_theta) << "theta at t = " << t;
    ASSERT_LE(std::abs(o.velocity[0]), bound_vx) << "vx at t = " << t;
    ASSERT_LE(std::abs(o.velocity[2]), bound_omega) << "omega at t = " << t;
    ASSERT_LE(std::abs(o.wheel_speed_rad_s[0]), bound_wheel1) << "wheel 1 at t = " << t;
    // Wheels 2 and 3 are each other's mirror image: equal and opposite speeds.
    ASSERT_NEAR(o.wheel_speed_rad_s[1], -o.wheel_speed_rad_s[2], bound_wheel1) << "t = " << t;
    if (k > 0) {
      // Along body -y, which with theta = 0 is world -Y, every sample further than the last.
      ASSERT_LT(o.velocity[1], 0.0) << "t = " << t;
      ASSERT_LT(o.pose[1], run[k - 1].pose[1]) << "t = " << t;
      ASSERT_GT(o.wheel_speed_rad_s[1], 0.0) << "t = " << t;
    }
  }
}

TEST_P(TwomrExperiments, CircleSpinsUpWheel1AndCurvesOneWay) {
  const auto [kind, drive] = GetParam();
  const double u = Magnitude(drive);
  const double duration_s = 2.0;
  const auto run = Simulate(kind, drive, {{0.0, {0.0, u, u}}}, duration_s);
  const RobotParams p;

  // Wheel 1 gets no torque (in voltage drive its armature is short-circuited at 0 V, which even
  // brakes it): only the contact friction turns it, toward rolling with the body,
  // rw*phidot1 -> d1.v + L*omega = -vx + L*omega. It must reach a clear speed, 0.5 rad/s (the
  // straight line keeps it below ~1e-9 rad/s), and at the end turn the way the body drags it, at
  // least half as fast as rolling would.
  const RobotObservation& end = run.back();
  const double wheel1_peak = MaxAbs(run, [](const RobotObservation& o) { return o.wheel_speed_rad_s[0]; });
  EXPECT_GT(wheel1_peak, 0.5);
  const double rolling_speed = (-end.velocity[0] + p.L * end.velocity[2]) / p.rw;
  EXPECT_GT(std::abs(rolling_speed), 0.5);
  EXPECT_NEAR(end.wheel_speed_rad_s[0], rolling_speed, 0.5 * std::abs(rolling_speed))
      << "wheel 1 does not follow the body's drag";

  // Constant sense of curvature: the heading grows at every sample, and consecutive chords of the
  // world path turn the same way (counter-clockwise: their cross product is positive), as long as
  // the robot is moving (chords of length zero carry no direction).
  int turning_chords = 0;
  for (std::size_t k = 1; k < run.size(); ++k) {
    ASSERT_GT(run[k].pose[2], run[k - 1].pose[2]) << "heading at t = " << k * kSampleDt;
    ASSERT_GT(run[k].velocity[2], 0.0) << "omega at t = " << k * kSampleDt;
    if (k + 1 < run.size()) {
      const double ax = run[k].pose[0] - run[k - 1].pose[0], ay = run[k].pose[1] - run[k - 1].pose[1];
      const double bx = run[k + 1].pose[0] - run[k].pose[0], by = run[k + 1].pose[1] - run[k].pose[1];
      const double cross = ax * by - ay * bx;
      ASSERT_GT(cross, 0.0) << "the path turns clockwise between t = " << (k - 1) * kSampleDt
                            << " and " << (k + 1) * kSampleDt << " s";
      ++turning_chords;
    }
  }
  EXPECT_EQ(turning_chords, static_cast<int>(run.size()) - 2);
  EXPECT_GT(end.pose[2], 1.0) << "the circle run should turn the robot by more than a radian";
}

TEST_P(TwomrExperiments, MirroredCommandsGiveMirroredPaths) {
  const auto [kind, drive] = GetParam();
  const double u = Magnitude(drive);
  // A command that is not its own mirror image, changing twice mid-run (once between samples).
  const std::vector<Step> steps = {{0.0, {0.3 * u, 0.7 * u, -0.2 * u}},
                                   {0.5173, {-0.4 * u, 0.1 * u, 0.6 * u}},
                                   {1.1, {0.2 * u, -0.5 * u, -0.1 * u}}};
  std::vector<Step> mirrored;
  for (const Step& s : steps) mirrored.push_back({s.t_s, {-s.value[0], -s.value[2], -s.value[1]}});
  const double duration_s = 1.6;
  const auto a = Simulate(kind, drive, steps, duration_s);
  const auto b = Simulate(kind, drive, mirrored, duration_s);
  ASSERT_EQ(a.size(), b.size());

  const SolverOptions solver = TightSolver();
  auto bound = [&](double scale) { return kSolverFactor * (solver.rtol * scale + solver.atol); };
  const double position_scale = std::max(MaxAbs(a, [](const RobotObservation& o) { return o.pose[0]; }),
                                         MaxAbs(a, [](const RobotObservation& o) { return o.pose[1]; }));
  const double theta_scale = MaxAbs(a, [](const RobotObservation& o) { return o.pose[2]; });
  const double velocity_scale = std::max(MaxAbs(a, [](const RobotObservation& o) { return o.velocity[0]; }),
                                         MaxAbs(a, [](const RobotObservation& o) { return o.velocity[1]; }));
  const double omega_scale = MaxAbs(a, [](const RobotObservation& o) { return o.velocity[2]; });
  double wheel_scale = 0;
  for (std::size_t w = 0; w < 3; ++w) {
    for (const RobotObservation& o : a) wheel_scale = std::max(wheel_scale, std::abs(o.wheel_speed_rad_s[w]));
  }
  // Without motion (or with a symmetric path) the mirror test would be empty.
  ASSERT_GT(std::abs(a.back().pose[0]), 0.01);
  ASSERT_GT(std::abs(a.back().pose[2]), 0.1);

  for (std::size_t k = 0; k < a.size(); ++k) {
    const RobotObservation& p = a[k];
    const RobotObservation& q = b[k];
    const double t = k * kSampleDt;
    ASSERT_NEAR(q.pose[0], -p.pose[0], bound(position_scale)) << "X at t = " << t;
    ASSERT_NEAR(q.pose[1], p.pose[1], bound(position_scale)) << "Y at t = " << t;
    ASSERT_NEAR(q.pose[2], -p.pose[2], bound(theta_scale)) << "theta at t = " << t;
    ASSERT_NEAR(q.velocity[0], -p.velocity[0], bound(velocity_scale)) << "vx at t = " << t;
    ASSERT_NEAR(q.velocity[1], p.velocity[1], bound(velocity_scale)) << "vy at t = " << t;
    ASSERT_NEAR(q.velocity[2], -p.velocity[2], bound(omega_scale)) << "omega at t = " << t;
    // The mirror maps wheel 1 onto itself and swaps wheels 2 and 3, each with its spin reversed.
    ASSERT_NEAR(q.wheel_speed_rad_s[0], -p.wheel_speed_rad_s[0], bound(wheel_scale)) << "t = " << t;
    ASSERT_NEAR(q.wheel_speed_rad_s[1], -p.wheel_speed_rad_s[2], bound(wheel_scale)) << "t = " << t;
    ASSERT_NEAR(q.wheel_speed_rad_s[2], -p.wheel_speed_rad_s[1], bound(wheel_scale)) << "t = " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(Twomr, TwomrExperiments,
                         testing::Values(Case{ModelKind::bond_graph, Drive::torque},
                                         Case{ModelKind::bond_graph, Drive::voltage},
                                         Case{ModelKind::newton_euler, Drive::torque},
                                         Case{ModelKind::newton_euler, Drive::voltage}),
                         CaseName);

}  // namespace
}  // namespace twomr::sim
