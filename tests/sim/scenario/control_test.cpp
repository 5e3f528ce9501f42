// The robot's firmware in a simulation (docs/model.md "Control"): the wheel-speed loops' step
// response and saturation, velocity commands in both frames, the path follower and its events,
// odometry against the true pose, bond graph against Newton-Euler under the same controller,
// determinism, actuator limits and the errors of bad commands.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>

#include "twomr/robot/kinematics.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

Command velocity(const Vec3& v, VelocityFrame frame = VelocityFrame::body, double t = 0) {
  Command c;
  c.t_s = t;
  c.kind = CommandKind::velocity;
  c.value = v;
  c.frame = frame;
  return c;
}

Command path(std::vector<Waypoint> points, double speed, double tolerance, double t = 0) {
  Command c;
  c.t_s = t;
  c.kind = CommandKind::waypoints;
  c.waypoints = std::move(points);
  c.speed_m_s = speed;
  c.tolerance_m = tolerance;
  return c;
}

RobotSpec robot(const std::string& id, Drive drive, std::vector<Command> commands) {
  RobotSpec r;
  r.id = id;
  r.drive = drive;
  r.commands = std::move(commands);
  return r;
}

SimulationConfig config(std::vector<RobotSpec> robots, double sample_dt = 0.005) {
  SimulationConfig c;
  c.sample_dt_s = sample_dt;
  c.robots = std::move(robots);
  return c;
}

// Rise time (10 % to 90 % of the final value) and overshoot of a step response y(t) from 0.
// Settling: the last time it was outside 2 % of the target.
struct StepFigures {
  double rise_s, overshoot, settling_s, final_error;
};
StepFigures step_figures(const std::vector<double>& t, const std::vector<double>& y, double target) {
  double t10 = -1, t90 = -1, peak = 0, settling = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double r = y[i] / target;
    if (t10 < 0 && r >= 0.1) t10 = t[i];
    if (t90 < 0 && r >= 0.9) t90 = t[i];
    if (std::abs(r - 1) > 0.02) settling = t[i];
    peak = std::max(peak, r);
  }
  return {t90 - t10, peak - 1, settling, std::abs(y.back() / target - 1)};
}

// docs/model.md "Control", step response: a small step of the wheel-speed targets (small enough
// that no wheel slips beyond its linear range), without acceleration limits.
TEST(WheelLoop, StepResponseMeetsTheDesignInBothDrives) {
  for (Drive drive : {Drive::torque, Drive::voltage}) {
    RobotSpec r = robot("r", drive, {velocity({0.01, 0, 0})});
    r.controller.max_accel_m_s2 = 0;
    r.controller.max_angular_accel_rad_s2 = 0;
    Simulation sim(config({r}));
    sim.advance_to(1.5);
    const Trajectory tr = sim.trajectory("r");
    const Vec3 target = inverse_kinematics(RobotParams{}, {0.01, 0, 0});
    const StepFigures wheel1 = step_figures(tr.t_s, tr.wheel_speed_rad_s[0], target[0]);
    SCOPED_TRACE(to_string(drive));
    EXPECT_LT(wheel1.rise_s, 0.2);
    EXPECT_GT(wheel1.rise_s, 0.02);
    EXPECT_LT(wheel1.overshoot, 0.05);
    EXPECT_LT(wheel1.settling_s, 0.3);
    EXPECT_LT(wheel1.final_error, 0.005);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(tr.wheel_speed_rad_s[i].back(), target[i], 0.005 * std::abs(target[0]));
      EXPECT_EQ(sim.state("r").control.target_rad_s[i], target[i]);
    }
    EXPECT_FALSE(sim.state("r").control.saturated);
  }
}

// A velocity beyond what the motors reach is accepted and shows as saturation: the output holds
// at its limit, the integrator does not wind up, and the loop recovers quickly once the command
// comes back within reach. In voltage drive the back-EMF caps the speed (12 V reach 18.75 rad/s);
// in torque drive nothing caps it, so the limit holds while the wheels accelerate.
TEST(WheelLoop, SaturationHoldsTheLimitWithoutWindUp) {
  RobotSpec r = robot("r", Drive::voltage, {velocity({0, 0, 40.0}), velocity({0, 0, 1.0}, VelocityFrame::body, 3.0)});
  r.controller.max_angular_accel_rad_s2 = 0;
  Simulation sim(config({r}));
  sim.advance_to(2.9);
  const ControlState& s = sim.control_state("r");
  const ControlLaw law = make_control_law(RobotParams{}, Drive::voltage, ControllerConfig{});
  EXPECT_TRUE(sim.state("r").control.saturated);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(s.input[i], law.limit);
    EXPECT_LE(std::abs(s.integral[i]), law.limit);
  }
  // Recovery: within 0.6 s of the command coming back within reach every wheel is within 2 %
  // of its target (a wound-up integrator would hold the output at the limit far longer).
  sim.advance_to(3.6);
  const Vec3 target = inverse_kinematics(RobotParams{}, {0, 0, 1.0});
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(sim.state("r").obs.wheel_speed_rad_s[i], target[i], 0.02 * target[i]);
  EXPECT_FALSE(sim.state("r").control.saturated);

  // Torque drive: the limit holds while the wheels slip and spin up towards 50 rad/s; released at
  // 0.3 s (down to 1 rad/s of yaw) the output leaves the limit as soon as the limit torque has
  // braked the drive train, J dphi / tau_limit with J = J_w + N^2 J_m (the ground's friction on
  // the spinning wheel only helps), within two ticks: the integrator held nothing to unwind.
  const double release_s = 0.3;
  RobotSpec t = robot("t", Drive::torque, {velocity({0, 0, 40.0}), velocity({0, 0, 1.0}, VelocityFrame::body, release_s)});
  t.controller.max_angular_accel_rad_s2 = 0;
  Simulation torque(config({t}));
  torque.advance_to(0.02);  // the wheels slip and spin up within some 0.05 s
  const ControlLaw torque_law = make_control_law(RobotParams{}, Drive::torque, ControllerConfig{});
  EXPECT_TRUE(torque.state("t").control.saturated);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(torque.control_state("t").input[i], torque_law.limit);
    EXPECT_LE(std::abs(torque.control_state("t").integral[i]), torque_law.limit);
  }
  torque.advance_to(release_s);
  const RobotParams p;
  const Vec3 slow = inverse_kinematics(p, {0, 0, 1.0});
  double brake_s = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const double dphi = std::abs(torque.state("t").obs.wheel_speed_rad_s[i] - slow[i]);
    brake_s = std::max(brake_s, (p.Jw + p.N * p.N * p.Jm) * dphi / torque_law.limit);
  }
  EXPECT_GT(brake_s, 0.02);  // the wheels were far from the new target
  const double T = torque_law.config.control_period_s;
  double last_saturated_s = release_s;
  for (int k = 1; k <= 40; ++k) {
    torque.advance_to(release_s + k * T);
    if (torque.state("t").control.saturated) last_saturated_s = release_s + k * T;
    for (std::size_t i = 0; i < 3; ++i) EXPECT_LE(std::abs(torque.control_state("t").integral[i]), torque_law.limit);
  }
  EXPECT_GT(last_saturated_s, release_s);  // it braked at the limit
  EXPECT_LE(last_saturated_s - release_s, brake_s + 2 * T);
}

// A world-frame command holds its world velocity within 1 % after settling (the 0.45 s ramp at
// 0.5 m/s^2 and the loops' settling), whatever the heading, at every sample from 1 s to 2.5 s,
// in both drives. The firmware turns it into the body frame with the odometry's heading, so this
// also says that heading stays within ~0.01 rad of the true one.
TEST(VelocityCommand, WorldFrameHoldsItsVelocityAtAnyHeading) {
  const Vec3 world{0.2, -0.1, 0};
  for (Drive drive : {Drive::voltage, Drive::torque}) {
    for (double heading : {0.0, 1.0, 2.5, -2.0}) {
      SCOPED_TRACE(std::string(to_string(drive)) + " heading " + std::to_string(heading));
      RobotSpec r = robot("r", drive, {velocity(world, VelocityFrame::world)});
      r.pose = {0, 0, heading};
      Simulation sim(config({r}, 0.01));
      sim.advance_to(2.5);
      const Trajectory tr = sim.trajectory("r", 1.0);
      ASSERT_GT(tr.size(), 100u);
      double worst = 0;
      for (std::size_t i = 0; i < tr.size(); ++i) {
        const Vec3 v = body_to_world({tr.vx_m_s[i], tr.vy_m_s[i], tr.omega_rad_s[i]}, tr.theta_rad[i]);
        worst = std::max(worst, std::hypot(v[0] - world[0], v[1] - world[1]));
      }
      EXPECT_LT(worst, 0.01 * std::hypot(world[0], world[1]));
    }
  }
}

// A pure rotation moves the centre only by what the slip moves it: the body velocity is the
// forward kinematics of the rim speeds plus the slips (r_w phi_dot + s = K v), so the centre's
// path is bounded by the integral of the wheel-speed and slip terms of its translation.
TEST(VelocityCommand, PureRotationTranslatesOnlyByTheSlip) {
  RobotSpec r = robot("r", Drive::torque, {velocity({0, 0, 1.5})});
  Simulation sim(config({r}));
  const RobotParams p;
  double bound = 0;
  RobotState before = sim.state("r");
  for (int k = 1; k <= 600; ++k) {
    sim.step(0.005);
    const RobotState now = sim.state("r");
    auto translation = [&](const RobotState& s) {
      Vec3 rim{};
      for (std::size_t i = 0; i < 3; ++i) rim[i] = s.obs.wheel_speed_rad_s[i] + s.obs.slip_m_s[i] / p.rw;
      const Vec3 v = forward_kinematics(p, rim);
      return std::hypot(v[0], v[1]);
    };
    bound += 0.5 * 0.005 * (translation(before) + translation(now));
    before = now;
  }
  const RobotState s = sim.state("r");
  EXPECT_GT(std::abs(s.obs.pose[2]), 3.0);  // it turned
  EXPECT_LE(std::hypot(s.obs.pose[0], s.obs.pose[1]), 1.05 * bound + 1e-6);
  EXPECT_LT(std::hypot(s.obs.pose[0], s.obs.pose[1]), 0.01);
}

Scenario load_scenario(const std::string& name) {
  const std::string file = std::string(TWOMR_SOURCE_DIR) + "/scenarios/" + name + ".json";
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file);
  return parse_scenario(nlohmann::json::parse(in));
}

// One robot's run sampled at every controller tick, with the slip-driven bound on its odometry
// error. The body velocity is K^-1 (r_w phi_dot + s) and the odometry integrates R(theta_odo)
// K^-1 r_w phi_dot, so the error e = pose - odometry (position) grows as
//   de/dt = R(theta) K^-1 s + (R(theta) - R(theta_odo)) K^-1 r_w phi_dot,
// |de/dt| <= |(K^-1 s)_xy| + |theta - theta_odo| |(K^-1 r_w phi_dot)_xy|: the bound is its
// trapezoidal integral, zero without slip.
struct TickSample {
  double t_s;
  RobotState state;
  double drift_bound_m;  // the integral above up to t_s
};
std::vector<TickSample> run_by_ticks(Simulation& sim, const std::string& id, const RobotParams& p, double duration_s) {
  const double T = ControllerConfig{}.control_period_s;
  auto rate = [&](const RobotState& s) {
    Vec3 slip_wheel{};
    for (std::size_t i = 0; i < 3; ++i) slip_wheel[i] = s.obs.slip_m_s[i] / p.rw;
    const Vec3 from_slip = forward_kinematics(p, slip_wheel);
    const Vec3 from_wheels = forward_kinematics(p, s.obs.wheel_speed_rad_s);
    return std::hypot(from_slip[0], from_slip[1]) +
           std::abs(s.obs.pose[2] - s.control.odometry[2]) * std::hypot(from_wheels[0], from_wheels[1]);
  };
  std::vector<TickSample> out{{0, sim.state(id), 0}};
  const auto ticks = static_cast<int>(std::lround(duration_s / T));
  for (int k = 1; k <= ticks; ++k) {
    sim.advance_to(k * T);
    RobotState now = sim.state(id);
    const double bound = out.back().drift_bound_m + 0.5 * T * (rate(out.back().state) + rate(now));
    out.push_back({k * T, std::move(now), bound});
  }
  return out;
}

double position_error(const RobotState& s) {
  return std::hypot(s.obs.pose[0] - s.control.odometry[0], s.obs.pose[1] - s.control.odometry[1]);
}

// Distance from (x, y) to the polyline through `points`.
double to_polyline(double x, double y, const std::vector<std::array<double, 2>>& points) {
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j + 1 < points.size(); ++j) {
    const auto [ax, ay] = points[j];
    const auto [bx, by] = points[j + 1];
    const double dx = bx - ax, dy = by - ay, length2 = dx * dx + dy * dy;
    const double u = length2 == 0 ? 0 : std::clamp(((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0);
    nearest = std::min(nearest, std::hypot(x - ax - u * dx, y - ay - u * dy));
  }
  return nearest;
}

// scenarios/square-path.json (a 1 m square at 0.3 m/s, tolerance 0.02 m, the default 0.5 m/s^2):
// events in order with their times, "arrived" at the last corner, and the corners turned inside
// the tolerance (docs/model.md "Path follower": the corner speed sqrt(a tolerance / sin(alpha/2))
// puts the odometry's turn within tolerance * sin(alpha/2) / 2 of the corner, plus the loops'
// lag; before the speed profile the track overshot every corner by 0.11 m). The follower steers
// by the odometry, so the true pose is where the odometry is plus what the slip moved it: with
// the paper preset's mu_w the true pose at each event is within the tolerance plus the slip's
// bound, and with no slip (mu_w = 50) within the tolerance itself.
void check_square_path(double mu_w, bool paper_preset) {
  Scenario scenario = load_scenario("square-path");
  ASSERT_EQ(scenario.config.robots.size(), 1u);
  RobotSpec& r = scenario.config.robots[0];
  if (!paper_preset) r.params["mu_w"] = mu_w;
  const RobotParams p = resolve_params(r);
  EXPECT_EQ(p.mu_w, mu_w);
  ASSERT_EQ(r.commands.size(), 1u);
  const std::vector<Waypoint> corners = r.commands[0].waypoints;
  const double tolerance = r.commands[0].tolerance_m, speed = r.commands[0].speed_m_s;
  const double a = r.controller.max_accel_m_s2;
  ASSERT_EQ(corners.size(), 4u);
  scenario.config.sample_dt_s = r.controller.control_period_s;  // a sample at every tick, so at every event
  Simulation sim(scenario.config);
  const std::vector<TickSample> run = run_by_ticks(sim, r.id, p, scenario.duration_s);

  const std::vector<SimEvent>& events = sim.events();
  ASSERT_EQ(events.size(), 5u);
  const double corner_speed = std::sqrt(a * tolerance / std::sin(std::numbers::pi / 4));
  double worst_event_excess = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(events[i].event, "waypoint");
    EXPECT_EQ(events[i].robot, r.id);
    EXPECT_EQ(events[i].index, static_cast<std::int64_t>(i));
    const auto k = static_cast<std::size_t>(std::lround(events[i].t_s / r.controller.control_period_s));
    ASSERT_LT(k, run.size());
    ASSERT_EQ(run[k].t_s, events[i].t_s);
    const RobotState& s = run[k].state;
    const Waypoint& w = corners[i];
    const double odometry_to_corner = std::hypot(s.control.odometry[0] - w.x_m, s.control.odometry[1] - w.y_m);
    const double true_to_corner = std::hypot(s.obs.pose[0] - w.x_m, s.obs.pose[1] - w.y_m);
    EXPECT_LE(odometry_to_corner, tolerance);
    // The tick before did not count it: it is reached when it first comes within the tolerance.
    EXPECT_GT(std::hypot(run[k - 1].state.control.odometry[0] - w.x_m, run[k - 1].state.control.odometry[1] - w.y_m),
              tolerance);
    EXPECT_LE(position_error(s), 1.05 * run[k].drift_bound_m + 1e-6);
    EXPECT_LE(true_to_corner, tolerance + 1.05 * run[k].drift_bound_m + 1e-6);
    worst_event_excess = std::max(worst_event_excess, true_to_corner - tolerance);
    // Each leg's time is the profile's (docs/model.md "Path follower"): its length outside the
    // tolerance circles at full speed V, what a ramp between V and the corner speed v_c loses,
    // (V - v_c)^2 / (2 a V) (from rest V / (2 a)), the turn inside the circle behind at v_c
    // (2 tolerance / v_c at most), and on the last leg the approach gain k's final creep
    // (ln(V / (k tolerance)) / k from V / k on). It never beats that without the turn by more
    // than a control period (the firmware's ramp steps at the start of its period), and the
    // loops' lag adds less than 0.25 s.
    const double k_gain = r.controller.approach_gain_1_s;
    const double ramp_loss = (speed - corner_speed) * (speed - corner_speed) / (2 * a * speed);
    double fastest = 0, turn = 0;
    if (i == 0) {
      const double side = std::hypot(w.x_m - r.pose[0], w.y_m - r.pose[1]);
      fastest = (side - tolerance) / speed + speed / (2 * a) + ramp_loss;
    } else {
      const double side = std::hypot(w.x_m - corners[i - 1].x_m, w.y_m - corners[i - 1].y_m);
      turn = 2 * tolerance / corner_speed;
      fastest = i < 3 ? (side - 2 * tolerance) / speed + 2 * ramp_loss
                      : (side - tolerance - speed / k_gain) / speed + std::log(speed / (k_gain * tolerance)) / k_gain + ramp_loss;
    }
    const double leg = events[i].t_s - (i == 0 ? 0.0 : events[i - 1].t_s);
    EXPECT_GT(leg, fastest - r.controller.control_period_s);
    EXPECT_LT(leg, fastest + turn + 0.25);
  }
  EXPECT_EQ(events[4].event, "arrived");
  EXPECT_EQ(events[4].index, 3);
  EXPECT_EQ(events[4].t_s, events[3].t_s);
  EXPECT_EQ(sim.waypoints(r.id).size(), 4u);
  if (!paper_preset) {
    EXPECT_LE(worst_event_excess, 0.0);  // no slip: the true pose is the odometry
  }

  // The track turns every corner inside the tolerance: no sample further from the square's legs
  // (from the start through the corners) than tolerance / 2 for the odometry the follower
  // steers by, and that plus the slip's bound for the true pose.
  std::vector<std::array<double, 2>> legs = {{r.pose[0], r.pose[1]}};
  for (const Waypoint& w : corners) legs.push_back({w.x_m, w.y_m});
  double worst_odometry = 0, worst_true = 0, worst_bound = 0;
  for (const TickSample& sample : run) {
    const RobotState& s = sample.state;
    worst_odometry = std::max(worst_odometry, to_polyline(s.control.odometry[0], s.control.odometry[1], legs));
    worst_true = std::max(worst_true, to_polyline(s.obs.pose[0], s.obs.pose[1], legs));
    worst_bound = std::max(worst_bound, sample.drift_bound_m);
  }
  EXPECT_LE(worst_odometry, tolerance / 2);
  EXPECT_LE(worst_true, tolerance / 2 + 1.05 * worst_bound + 1e-6);
  EXPECT_LE(worst_true, tolerance);
  // At rest at the last corner, where it arrived.
  const RobotState end = run.back().state;
  EXPECT_LT(std::hypot(end.control.odometry[0] - corners[3].x_m, end.control.odometry[1] - corners[3].y_m), tolerance);
  EXPECT_LT(std::hypot(end.obs.velocity[0], end.obs.velocity[1]), 1e-3);
  ::testing::Test::RecordProperty("worst_true_cross_track_m", std::to_string(worst_true));
  ::testing::Test::RecordProperty("worst_event_excess_m", std::to_string(worst_event_excess));
  ::testing::Test::RecordProperty("worst_drift_bound_m", std::to_string(worst_bound));
}

TEST(PathFollower, SquarePathTurnsEveryCornerWithinTheToleranceWithThePaperSlip) {
  check_square_path(RobotParams{}.mu_w, true);
}

TEST(PathFollower, SquarePathWithoutSlipPassesEveryCornerWithinTheTolerance) { check_square_path(50.0, false); }

// The corner speed at other turns: a reversal (sqrt(a tolerance): it brakes to a stop at the
// corner and comes back, no overshoot along the line), an acute turn (150 degrees) and a repeated
// waypoint (no direction: treated as a reversal, both events at one tick, and never a stall).
// The odometry the follower steers by stays within tolerance / 2 of the legs, and every path
// arrives. (Before the speed profile the reversal overshot its corner by 0.078 m, the acute turn
// by 0.14 m.)
TEST(PathFollower, ReversalsAcuteTurnsAndRepeatedWaypointsStayInsideTheirCorners) {
  struct Case {
    const char* id;
    Pose start;
    std::vector<Waypoint> points;
    double speed, tolerance;
  };
  const std::vector<Case> cases = {
      {"reversal", {0, 0, 0}, {{0.4, 0, 0, 0}, {0, 0, 0, 0}}, 0.3, 0.02},
      {"acute", {0, -1, 0}, {{0.4, -1, 0, 0}, {0.0, -0.8, 0, 0}, {0.4, -0.6, 0, 0}}, 0.4, 0.03},
      {"repeated", {0, 1, 0}, {{0.3, 1, 0, 0}, {0.3, 1, 0, 0}, {0.3, 1.3, 0, 0}}, 0.3, 0.02},
  };
  std::vector<RobotSpec> robots;
  for (const Case& c : cases) {
    RobotSpec r = robot(c.id, Drive::voltage, {path(c.points, c.speed, c.tolerance)});
    r.pose = c.start;
    robots.push_back(r);
  }
  Simulation sim(config(robots));
  sim.advance_to(7.0);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.id);
    std::vector<std::array<double, 2>> legs = {{c.start[0], c.start[1]}};
    for (const Waypoint& w : c.points) legs.push_back({w.x_m, w.y_m});
    const Trajectory tr = sim.trajectory(c.id);
    double worst = 0, furthest_x = 0;
    for (std::size_t i = 0; i < tr.size(); ++i) {
      worst = std::max(worst, to_polyline(tr.odometry_x_m[i], tr.odometry_y_m[i], legs));
      furthest_x = std::max(furthest_x, tr.odometry_x_m[i]);
    }
    EXPECT_LE(worst, c.tolerance / 2);
    EXPECT_LE(furthest_x, c.points[0].x_m + c.tolerance / 2);  // not past the first corner
    std::vector<std::int64_t> reached;
    double arrived_t = -1, last_waypoint_t = -1;
    for (const SimEvent& e : sim.events()) {
      if (e.robot != c.id) continue;
      if (e.event == "waypoint") {
        reached.push_back(*e.index);
        last_waypoint_t = e.t_s;
      }
      if (e.event == "arrived") arrived_t = e.t_s;
    }
    std::vector<std::int64_t> all(c.points.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<std::int64_t>(i);
    EXPECT_EQ(reached, all);
    EXPECT_EQ(arrived_t, last_waypoint_t);
    EXPECT_LT(std::hypot(sim.state(c.id).obs.velocity[0], sim.state(c.id).obs.velocity[1]), 1e-3);
  }
  // The repeated waypoint is reached twice at one tick.
  std::vector<double> repeated;
  for (const SimEvent& e : sim.events()) {
    if (e.robot == "repeated" && e.event == "waypoint" && *e.index < 2) repeated.push_back(e.t_s);
  }
  ASSERT_EQ(repeated.size(), 2u);
  EXPECT_EQ(repeated[0], repeated[1]);
}

// Without slip the odometry is the true pose; with slip it drifts by the integrated slip.
TEST(Odometry, EqualsThePoseWithoutSlip) {
  RobotSpec r = robot("r", Drive::torque, {velocity({0.1, 0.05, 0.3}), velocity({-0.1, 0.0, -0.2}, VelocityFrame::body, 1.5)});
  r.params = {{"mu_w", 50.0}};
  Simulation sim(config({r}));
  sim.advance_to(3.0);
  const Trajectory tr = sim.trajectory("r");
  double worst = 0, worst_theta = 0;
  for (std::size_t i = 0; i < tr.size(); ++i) {
    worst = std::max(worst, std::hypot(tr.odometry_x_m[i] - tr.x_m[i], tr.odometry_y_m[i] - tr.y_m[i]));
    worst_theta = std::max(worst_theta, std::abs(tr.odometry_theta_rad[i] - tr.theta_rad[i]));
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(worst_theta, 1e-3);
  EXPECT_GT(std::hypot(tr.x_m.back(), tr.y_m.back()), 0.05);  // it went somewhere
}

// The issue's "odometry within 1e-3 m on gentle commands" does not hold with the paper preset's
// mu_w: moving across their rollers the wheels must drive against the rollers' Coulomb friction
// mu_r N, and the smoothed drive friction gives that force only at a steady drive slip (about
// 1/k_slip times tan(pi/2 * force / (mu_w N))); the odometry, which sees only the wheels, misses it. The drift is what that slip
// gives (within the bound of run_by_ticks at every tick, the heading error the integral of the
// slips' yaw term), and it exceeds 1e-3 m within the 3 s (docs/model.md gives the figures).
TEST(Odometry, GentleCommandsDriftByTheRollerFrictionSlipWithThePaperPreset) {
  for (Drive drive : {Drive::voltage, Drive::torque}) {
    SCOPED_TRACE(to_string(drive));
    const RobotParams p;
    Simulation sim(config({robot("r", drive, {velocity({0.1, 0, 0})})}));
    const std::vector<TickSample> run = run_by_ticks(sim, "r", p, 3.0);
    double yaw_predicted = 0;
    auto yaw_of_slip = [&](const RobotState& s) { return (s.obs.slip_m_s[0] + s.obs.slip_m_s[1] + s.obs.slip_m_s[2]) / (3 * p.L); };
    for (std::size_t k = 1; k < run.size(); ++k) {
      const RobotState& s = run[k].state;
      yaw_predicted += 0.5 * (run[k].t_s - run[k - 1].t_s) * (yaw_of_slip(run[k - 1].state) + yaw_of_slip(s));
      EXPECT_LE(position_error(s), 1.05 * run[k].drift_bound_m + 1e-7) << "t = " << run[k].t_s;
      EXPECT_NEAR(s.obs.pose[2] - s.control.odometry[2], yaw_predicted, 0.05 * std::abs(yaw_predicted) + 1e-6)
          << "t = " << run[k].t_s;
    }
    const RobotState& end = run.back().state;
    EXPECT_NEAR(end.obs.pose[0], 0.3, 0.02);  // 3 s at 0.1 m/s after the 0.2 s ramp
    EXPECT_GT(position_error(end), 1e-3);
    ::testing::Test::RecordProperty(std::string("drift_after_3s_m_") + to_string(drive), std::to_string(position_error(end)));
  }
}

// scenarios/slip-drift.json: velocity steps beyond traction. The odometry runs visibly away from
// the true pose, by what the model's slips give: the heading error is their integrated yaw term,
// the position error within their bound at every tick.
TEST(Odometry, SlipDriftScenarioDriftsByTheIntegratedSlip) {
  Scenario scenario = load_scenario("slip-drift");
  ASSERT_EQ(scenario.config.robots.size(), 1u);
  const RobotSpec& r = scenario.config.robots[0];
  const RobotParams p = resolve_params(r);
  Simulation sim(scenario.config);
  const std::vector<TickSample> run = run_by_ticks(sim, r.id, p, scenario.duration_s);
  double yaw_predicted = 0, worst_heading = 0, worst_position = 0;
  auto yaw_of_slip = [&](const RobotState& s) { return (s.obs.slip_m_s[0] + s.obs.slip_m_s[1] + s.obs.slip_m_s[2]) / (3 * p.L); };
  for (std::size_t k = 1; k < run.size(); ++k) {
    const RobotState& s = run[k].state;
    yaw_predicted += 0.5 * (run[k].t_s - run[k - 1].t_s) * (yaw_of_slip(run[k - 1].state) + yaw_of_slip(s));
    const double heading_error = s.obs.pose[2] - s.control.odometry[2];
    EXPECT_NEAR(heading_error, yaw_predicted, 0.05 * std::abs(yaw_predicted) + 1e-4) << "t = " << run[k].t_s;
    EXPECT_LE(position_error(s), 1.05 * run[k].drift_bound_m + 1e-6) << "t = " << run[k].t_s;
    worst_heading = std::max(worst_heading, std::abs(heading_error));
    worst_position = std::max(worst_position, position_error(s));
  }
  EXPECT_GT(worst_heading, 0.3);   // visibly wrong: tens of degrees
  EXPECT_GT(worst_position, 0.1);  // and a tenth of a metre
}

// Bond graph and Newton-Euler under the same firmware agree within property 1's bound
// (docs/model.md "Properties", tests/sim/robot/twomr_agreement_test.cpp):
//   |BG - NE| <= 200 (rtol * scale + atol) per quantity, scale its largest |value| in the run,
// in both drives, on a path (with a heading) and velocity commands in both frames; the firmware's
// decisions (the ticks its waypoints are reached at) are the same, and the difference is solver
// error: it shrinks with the tolerance. (Measured: at most 3 % of the bound, 4e-5 rad/s on a wheel
// at rtol 1e-6.)
struct ClosedLoopComparison {
  std::array<double, 12> worst_ratio{};  // max |BG - NE| / bound per quantity
  std::array<double, 12> worst{};        // max |BG - NE| per quantity
};
ClosedLoopComparison compare_models(Drive drive, double rtol) {
  std::vector<RobotSpec> robots;
  for (ModelKind kind : {ModelKind::bond_graph, ModelKind::newton_euler}) {
    RobotSpec r = robot(kind == ModelKind::bond_graph ? "bg" : "ne", drive,
                        {path({{0.3, 0.1, 0, 0}, {0.2, 0.3, 1.0, 1}}, 0.3, 0.01),
                         velocity({0.1, -0.2, 0.5}, VelocityFrame::world, 3.5), velocity({0.2, 0, -1.0}, VelocityFrame::body, 4.2)});
    r.model = kind;
    robots.push_back(r);
  }
  SimulationConfig c = config(robots);
  c.solver.rtol = rtol;
  c.solver.atol = rtol * 1e-3;
  Simulation sim(c);
  sim.advance_to(5.0);
  const Trajectory a = sim.trajectory("bg"), b = sim.trajectory("ne");
  const std::array<const std::vector<double>*, 12> qa = {&a.x_m, &a.y_m, &a.theta_rad, &a.vx_m_s, &a.vy_m_s, &a.omega_rad_s,
                                                         &a.wheel_speed_rad_s[0], &a.wheel_speed_rad_s[1], &a.wheel_speed_rad_s[2],
                                                         &a.odometry_x_m, &a.odometry_y_m, &a.odometry_theta_rad};
  const std::array<const std::vector<double>*, 12> qb = {&b.x_m, &b.y_m, &b.theta_rad, &b.vx_m_s, &b.vy_m_s, &b.omega_rad_s,
                                                         &b.wheel_speed_rad_s[0], &b.wheel_speed_rad_s[1], &b.wheel_speed_rad_s[2],
                                                         &b.odometry_x_m, &b.odometry_y_m, &b.odometry_theta_rad};
  ClosedLoopComparison out;
  for (std::size_t q = 0; q < 12; ++q) {
    double scale = 0;
    for (std::size_t i = 0; i < a.size(); ++i) scale = std::max({scale, std::abs((*qa[q])[i]), std::abs((*qb[q])[i])});
    const double bound = 200 * (c.solver.rtol * scale + c.solver.atol);
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double diff = std::abs((*qa[q])[i] - (*qb[q])[i]);
      out.worst[q] = std::max(out.worst[q], diff);
      out.worst_ratio[q] = std::max(out.worst_ratio[q], diff / bound);
    }
  }
  // The same decisions: the path events at the same ticks for both robots.
  std::vector<std::pair<double, std::string>> bg, ne;
  for (const SimEvent& e : sim.events()) (e.robot == "bg" ? bg : ne).push_back({e.t_s, e.event + std::to_string(e.index.value_or(-1))});
  EXPECT_EQ(bg.size(), 3u);
  EXPECT_EQ(bg, ne);
  return out;
}

TEST(Agreement, BondGraphAndNewtonEulerWithTheSameController) {
  for (Drive drive : {Drive::voltage, Drive::torque}) {
    SCOPED_TRACE(to_string(drive));
    const ClosedLoopComparison loose = compare_models(drive, 1e-6), tight = compare_models(drive, 1e-8);
    for (std::size_t q = 0; q < 12; ++q) {
      SCOPED_TRACE(q);
      EXPECT_LE(loose.worst_ratio[q], 1.0);
      EXPECT_LE(tight.worst_ratio[q], 1.0);
      // A 100-fold tighter tolerance shrinks solver error some 100-fold (at least 20-fold here);
      // a difference between the models would not shrink at all.
      EXPECT_GT(loose.worst[q], 10 * tight.worst[q]);
    }
  }
}

std::string bytes_of(const Simulation& sim) {
  nlohmann::json j = nlohmann::json::array();
  for (const Trajectory& t : sim.trajectories()) {
    j.push_back({t.t_s, t.x_m, t.y_m, t.theta_rad, t.vx_m_s, t.vy_m_s, t.omega_rad_s, t.wheel_speed_rad_s,
                 t.odometry_x_m, t.odometry_y_m, t.odometry_theta_rad});
  }
  for (const SimEvent& e : sim.events()) j.push_back({e.t_s, e.robot, e.event, e.index.value_or(-1)});
  for (const RobotState& s : sim.states()) j.push_back({s.obs.pose, s.control.odometry, s.control.target_rad_s, s.control.saturated});
  return j.dump();
}

// Identical bytes on 1 and 2 threads and however the run is cut, live commands included.
TEST(Determinism, ThreadsAndCutsDoNotChangeABit) {
  auto make = [] {
    return config({robot("a", Drive::voltage, {path({{0.2, 0, 0, 0}, {0.2, 0.2, 0, 0}}, 0.3, 0.02)}),
                   robot("b", Drive::torque, {velocity({0.1, 0, 0.5}), velocity({0, 0.1, 0}, VelocityFrame::world, 0.8)})},
                  0.01);
  };
  Simulation whole(make());
  whole.send_command("b", 1.2, velocity({0.05, 0, 0}));
  whole.advance_to(2.5);
  const std::string expected = bytes_of(whole);

  ThreadPool pool(2);
  Simulation threaded(make());
  threaded.send_command("b", 1.2, velocity({0.05, 0, 0}));
  threaded.advance_to(2.5, &pool);
  EXPECT_EQ(bytes_of(threaded), expected);

  Simulation cut(make());
  for (double t : {0.0013, 0.1, 0.3337, 0.8, 1.2}) cut.advance_to(t);
  cut.send_command("b", 1.2, velocity({0.05, 0, 0}));  // live, at the current time
  for (double t : {1.2049, 1.9, 2.5}) cut.advance_to(t);
  EXPECT_EQ(bytes_of(cut), expected);
}

// Actuator limits: a raw command beyond them is clipped as a motor driver clips it, and shown.
TEST(ActuatorLimits, RawCommandsAreClippedAndShown) {
  RobotSpec v = robot("v", Drive::voltage, {});
  Command input;
  input.value = {0, 1000, -1000};
  v.commands = {input};
  RobotSpec t = robot("t", Drive::torque, {});
  input.value = {0, 1.0, 1.0};  // the paper's circle: within the limits
  t.commands = {input};
  Simulation sim(config({v, t}));
  sim.advance_to(2.0);
  const RobotParams p;
  EXPECT_TRUE(sim.state("v").control.saturated);
  EXPECT_EQ(sim.control_state("v").input[1], p.V_max);
  EXPECT_EQ(sim.control_state("v").input[2], -p.V_max);
  // No faster than the back-EMF allows at the supply voltage.
  for (std::size_t i = 0; i < 3; ++i) EXPECT_LT(std::abs(sim.state("v").obs.wheel_speed_rad_s[i]), p.V_max / (p.N * p.kt));
  EXPECT_FALSE(sim.state("t").control.saturated);
}

TEST(Timeout, StopsWhenNoCommandCame) {
  RobotSpec r = robot("r", Drive::voltage, {velocity({0.2, 0, 0})});
  r.controller.timeout_s = 0.5;
  Simulation sim(config({r}));
  sim.advance_to(0.45);
  EXPECT_GT(sim.state("r").obs.velocity[0], 0.1);
  sim.advance_to(2.0);
  EXPECT_LT(std::abs(sim.state("r").obs.velocity[0]), 1e-3);
  EXPECT_EQ(sim.state("r").control.target_rad_s, Vec3{});
}

void expect_field(const std::function<void()>& f, const std::string& field) {
  try {
    f();
    ADD_FAILURE() << "no error for " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
  }
}

TEST(BadCommands, NameTheField) {
  auto spec_with = [](const std::string& command) {
    return nlohmann::json::parse(R"({"id": "r", "commands": [)" + command + "]}");
  };
  expect_field([&] { parse_robot_spec(spec_with(R"({"t": 0, "velocity": [1, 0, 0], "frame": "robot"})"), "robots[0]"); },
               "robots[0].commands[0].frame");
  expect_field([&] { parse_robot_spec(spec_with(R"({"t": 0, "waypoints": []})"), "robots[0]"); },
               "robots[0].commands[0].waypoints");
  expect_field([&] { parse_robot_spec(spec_with(R"({"t": 0, "waypoints": [[1, 2]], "speed": -1})"), "robots[0]"); },
               "robots[0].commands[0].speed");
  expect_field([&] { parse_robot_spec(spec_with(R"({"t": 0, "waypoints": [[1, 2], [3]]})"), "robots[0]"); },
               "robots[0].commands[0].waypoints[1]");
  expect_field([&] { parse_robot_spec(spec_with(R"({"t": 0, "velocity": [1, 0, 0], "torque": [0, 0, 0]})"), "robots[0]"); },
               "robots[0].commands[0].torque");
  expect_field([&] { parse_robot_spec(nlohmann::json::parse(R"({"id": "r", "controller": {"kp": -1}})"), "robots[0]"); },
               "robots[0].controller.kp");
  RobotSpec r = robot("r", Drive::voltage, {});
  r.controller.max_accel_m_s2 = 0;
  Simulation sim(config({r}));
  expect_field([&] { sim.send_command("r", 0, velocity({0, std::nan(""), 0})); }, "velocity");
  expect_field([&] { sim.send_command("r", 0, path({{0, std::numeric_limits<double>::infinity(), 0, 0}}, 0.3, 0.02)); },
               "waypoints[0][1]");
  expect_field([&] { sim.send_command("r", 0, path({}, 0.3, 0.02)); }, "waypoints");
  expect_field([&] { sim.send_command("r", 0, path({{1, 1, 0, 0}}, -0.3, 0.02)); }, "speed");
  // Beyond reach is accepted, never clipped silently: the state shows the saturation.
  sim.send_command("r", 0, velocity({5.0, 0, 0}));
  sim.advance_to(0.5);
  EXPECT_TRUE(sim.state("r").control.saturated);
}

}  // namespace
}  // namespace twomr::sim
