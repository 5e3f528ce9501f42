// The firmware of docs/model.md "Control": odometry, velocity setpoints, the path follower and the
// wheel-speed PI loops, one tick at a time.
#include "twomr/robot/controller.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "twomr/robot/kinematics.hpp"

namespace twomr::sim {
namespace {

void require(bool ok, const std::string& path, const std::string& field, const std::string& rule, double value) {
  if (!ok) {
    const std::string name = path.empty() ? field : path + "." + field;
    throw InputError(name, name + " must be " + rule + " (got " + format_number(value) + ")");
  }
}

// Limits the change from `from` to `to` to max_translation (norm of the vx, vy part) and
// max_rotation (the omega part); a limit of 0 is no limit.
Vec3 ramp(const Vec3& from, const Vec3& to, double max_translation, double max_rotation) {
  Vec3 out = to;
  const double dx = to[0] - from[0], dy = to[1] - from[1];
  const double norm = std::hypot(dx, dy);
  if (max_translation > 0 && norm > max_translation) {
    out[0] = from[0] + dx * (max_translation / norm);
    out[1] = from[1] + dy * (max_translation / norm);
  }
  const double dw = to[2] - from[2];
  if (max_rotation > 0 && std::abs(dw) > max_rotation) out[2] = from[2] + std::copysign(max_rotation, dw);
  return out;
}

Vec3 in_frame(const Vec3& v, VelocityFrame from, VelocityFrame to, double theta) {
  if (from == to) return v;
  return to == VelocityFrame::world ? body_to_world(v, theta) : world_to_body(v, theta);
}

// Dead reckoning over one period from the wheel speeds at its two ends (trapezoidal in the body
// frame, heading at the midpoint), as firmware integrates its encoders.
void update_odometry(const ControlLaw& law, ControlState& s, const Vec3& wheel_speed_rad_s) {
  if (!s.odometry_started) {
    s.odometry_wheel_rad_s = wheel_speed_rad_s;
    s.odometry_started = 1;
    return;
  }
  const Vec3 before = forward_kinematics(law.params, s.odometry_wheel_rad_s);
  const Vec3 now = forward_kinematics(law.params, wheel_speed_rad_s);
  const double T = law.config.control_period_s;
  const double vx = 0.5 * (before[0] + now[0]), vy = 0.5 * (before[1] + now[1]), w = 0.5 * (before[2] + now[2]);
  const double heading = s.odometry[2] + 0.5 * w * T;
  s.odometry[0] += T * (std::cos(heading) * vx - std::sin(heading) * vy);
  s.odometry[1] += T * (std::sin(heading) * vx + std::cos(heading) * vy);
  s.odometry[2] += T * w;
  s.odometry_wheel_rad_s = wheel_speed_rad_s;
}

// The speed at which the follower may pass waypoint i (docs/model.md "Path follower", corner
// speed). It reaches waypoint i's tolerance circle at speed v on the incoming leg u_in and turns its
// velocity to v on the outgoing leg u_out at the acceleration limit a, which takes
// T = 2 v sin(alpha/2) / a (alpha the turn angle). Its track over that turn is the parabola with
// control points the entry point, the corner and the exit point when v T / 2 = tolerance: it stays
// inside the corner (no overshoot) and passes it at tolerance * sin(alpha/2) / 2. Hence
// v = sqrt(a * tolerance / sin(alpha/2)): infinite for a straight pass, sqrt(a * tolerance) for a
// reversal or a repeated waypoint (never 0, so the robot never waits at a corner). The first leg
// starts where the robot was when the path came; the last waypoint is a stop (0).
double corner_speed(const ControlLaw& law, const ControlState& s, std::int64_t i) {
  const double a = law.config.max_accel_m_s2;
  const auto n = static_cast<std::int64_t>(s.path.size());
  if (i >= n - 1) return 0;
  const Waypoint& here = s.path[static_cast<std::size_t>(i)];
  const Waypoint& next = s.path[static_cast<std::size_t>(i + 1)];
  const double from_x = i > 0 ? s.path[static_cast<std::size_t>(i - 1)].x_m : s.path_start_x_m;
  const double from_y = i > 0 ? s.path[static_cast<std::size_t>(i - 1)].y_m : s.path_start_y_m;
  const double in_x = here.x_m - from_x, in_y = here.y_m - from_y;
  const double out_x = next.x_m - here.x_m, out_y = next.y_m - here.y_m;
  const double in_norm = std::hypot(in_x, in_y), out_norm = std::hypot(out_x, out_y);
  // sin(alpha/2) = |u_out - u_in| / 2; a leg of no length has no direction: the worst turn.
  const double half_turn_sin =
      in_norm == 0 || out_norm == 0
          ? 1.0
          : std::min(1.0, 0.5 * std::hypot(out_x / out_norm - in_x / in_norm, out_y / out_norm - in_y / in_norm));
  if (half_turn_sin == 0) return std::numeric_limits<double>::infinity();
  return std::sqrt(a * s.path_tolerance_m / half_turn_sin);
}

// The path follower's velocity command (world frame) at the odometry pose; records the waypoints
// reached.
Vec3 follow_path(const ControlLaw& law, ControlState& s, std::vector<ControlEvent>& events) {
  const auto n = static_cast<std::int64_t>(s.path.size());
  const Pose& p = s.odometry;
  while (s.path_index < n) {
    const Waypoint& w = s.path[static_cast<std::size_t>(s.path_index)];
    const double distance = std::hypot(w.x_m - p[0], w.y_m - p[1]);
    const bool last = s.path_index == n - 1;
    const bool heading_ok =
        !last || !w.has_theta || std::abs(wrap_angle(w.theta_rad - p[2])) <= law.config.heading_tolerance_rad;
    if (!(distance <= s.path_tolerance_m && heading_ok)) break;
    events.push_back({"waypoint", s.path_index});
    if (last) events.push_back({"arrived", s.path_index});
    ++s.path_index;
  }
  if (s.path_index >= n) return Vec3{};
  const Waypoint& w = s.path[static_cast<std::size_t>(s.path_index)];
  const double dx = w.x_m - p[0], dy = w.y_m - p[1];
  const double distance = std::hypot(dx, dy);
  double speed = s.path_speed_m_s;
  if (s.path_index == n - 1) speed = std::min(speed, law.config.approach_gain_1_s * distance);
  // The speed profile: no faster than it can brake to the corner speed of waypoint i by its
  // tolerance circle, nor than it can have sped up from the corner speed of the waypoint before
  // since leaving that one's circle, so that each turn is the one corner_speed plans for.
  const double a = law.config.max_accel_m_s2;
  if (a > 0) {
    // A corner is passed at its tolerance circle; the last waypoint is braked for at itself (the
    // approach gain brings the robot in to its circle), so that it does not creep to the circle.
    const double arrive = corner_speed(law, s, s.path_index);
    const double to_go = s.path_index == n - 1 ? distance : std::max(distance - s.path_tolerance_m, 0.0);
    speed = std::min(speed, std::sqrt(arrive * arrive + 2 * a * to_go));
    if (s.path_index > 0) {
      const Waypoint& left = s.path[static_cast<std::size_t>(s.path_index - 1)];
      const double depart = corner_speed(law, s, s.path_index - 1);
      const double gone = std::max(std::hypot(p[0] - left.x_m, p[1] - left.y_m) - s.path_tolerance_m, 0.0);
      speed = std::min(speed, std::sqrt(depart * depart + 2 * a * gone));
    }
  }
  Vec3 v{};
  if (distance > 0) {
    v[0] = speed * dx / distance;
    v[1] = speed * dy / distance;
  }
  const double heading = w.has_theta ? w.theta_rad : s.hold_heading_rad;
  v[2] = std::clamp(law.config.heading_gain_1_s * wrap_angle(heading - p[2]), -law.config.max_omega_rad_s,
                    law.config.max_omega_rad_s);
  return v;
}

}  // namespace

void ControllerConfig::validate(const std::string& path) const {
  auto positive = [&](double v, const char* field) { require(std::isfinite(v) && v > 0, path, field, "finite and > 0", v); };
  auto non_negative = [&](double v, const char* field) {
    require(std::isfinite(v) && v >= 0, path, field, "finite and >= 0", v);
  };
  positive(control_period_s, "control_period_s");
  positive(bandwidth_rad_s, "bandwidth_rad_s");
  positive(damping, "damping");
  if (kp) non_negative(*kp, "kp");
  if (ki) non_negative(*ki, "ki");
  non_negative(max_accel_m_s2, "max_accel_m_s2");
  non_negative(max_angular_accel_rad_s2, "max_angular_accel_rad_s2");
  non_negative(timeout_s, "timeout_s");
  non_negative(heading_gain_1_s, "heading_gain_1_s");
  positive(max_omega_rad_s, "max_omega_rad_s");
  non_negative(approach_gain_1_s, "approach_gain_1_s");
  positive(heading_tolerance_rad, "heading_tolerance_rad");
}

const char* to_string(ControlMode mode) {
  switch (mode) {
    case ControlMode::velocity: return "velocity";
    case ControlMode::path: return "path";
    case ControlMode::open_loop: break;
  }
  return "open-loop";
}

const char* to_string(VelocityFrame frame) { return frame == VelocityFrame::world ? "world" : "body"; }

ControlLaw make_control_law(const RobotParams& p, Drive drive, const ControllerConfig& config) {
  ControlLaw law;
  law.params = p;
  law.drive = drive;
  law.config = config;
  // Each wheel of a translating robot carries its drive train and two thirds of the body's mass
  // at the rim (docs/model.md "Control"), and the viscous losses the same way.
  const double inertia = p.Jw + p.N * p.N * p.Jm + 2.0 / 3.0 * p.m * p.rw * p.rw;
  const double damping = p.N * p.N * p.Bm + 2.0 / 3.0 * p.beta_x * p.rw * p.rw;
  const double wn = config.bandwidth_rad_s, zeta = config.damping;
  double kp = 0, ki = 0;
  if (drive == Drive::torque) {
    kp = 2 * zeta * wn * inertia - damping;
    ki = wn * wn * inertia;
    law.limit = p.N * p.kt * p.I_max;
  } else {
    // Armature inductance neglected (its time constant is far below the loop's): the motor is a
    // torque gain N kt / Ra on the voltage with the back-EMF damping N^2 kt^2 / Ra.
    const double gain = p.N * p.kt / p.Ra;
    const double back_emf = p.N * p.N * p.kt * p.kt / p.Ra;
    kp = (2 * zeta * wn * inertia - damping - back_emf) / gain;
    ki = wn * wn * inertia / gain;
    law.limit = p.V_max;
  }
  law.kp = config.kp.value_or(std::max(kp, 0.0));
  law.ki = config.ki.value_or(ki);
  return law;
}

ControlState initial_control_state(const Pose& pose) {
  ControlState s;
  s.odometry = pose;
  s.hold_heading_rad = pose[2];
  return s;
}

double tick_time(const ControlLaw& law, std::int64_t k) { return static_cast<double>(k) * law.config.control_period_s; }

Vec3 clip_input(const ControlLaw& law, const Vec3& demand, std::int32_t& saturated) {
  saturated = 0;
  Vec3 out = demand;
  for (std::size_t i = 0; i < 3; ++i) {
    if (std::abs(demand[i]) > law.limit) {
      out[i] = std::copysign(law.limit, demand[i]);
      saturated |= 1 << i;
    }
  }
  return out;
}

void command_input(const ControlLaw& law, ControlState& s, const Vec3& demand) {
  s.mode = ControlMode::open_loop;
  s.loop_closed = 0;
  s.input = clip_input(law, demand, s.saturated);
  s.target_rad_s = Vec3{};
  s.path.clear();
}

void command_velocity(ControlState& s, double t_s, const Vec3& velocity, VelocityFrame frame) {
  s.mode = ControlMode::velocity;
  s.velocity_command = velocity;
  s.frame = frame;
  s.command_t_s = t_s;
  s.timed_out = 0;
  s.path.clear();
}

void command_path(ControlState& s, double t_s, std::vector<Waypoint> waypoints, double speed_m_s, double tolerance_m) {
  s.mode = ControlMode::path;
  s.path = std::move(waypoints);
  s.path_speed_m_s = speed_m_s;
  s.path_tolerance_m = tolerance_m;
  s.path_index = 0;
  s.hold_heading_rad = s.odometry[2];
  s.path_start_x_m = s.odometry[0];
  s.path_start_y_m = s.odometry[1];
  s.command_t_s = t_s;
  s.timed_out = 0;
}

bool control_tick(const ControlLaw& law, ControlState& s, double t_s, const Vec3& wheel_speed_rad_s,
                  std::vector<ControlEvent>& events) {
  ++s.next_tick;
  update_odometry(law, s, wheel_speed_rad_s);
  if (s.mode == ControlMode::open_loop) return false;

  const ControllerConfig& c = law.config;
  const double T = c.control_period_s;
  const double theta = s.odometry[2];
  Vec3 command{};
  VelocityFrame frame = VelocityFrame::world;
  if (s.mode == ControlMode::velocity) {
    frame = s.frame;
    if (c.timeout_s > 0 && t_s - s.command_t_s >= c.timeout_s) s.timed_out = 1;
    if (!s.timed_out) command = s.velocity_command;
  } else {
    command = follow_path(law, s, events);
  }

  if (!s.loop_closed) {
    // Bumpless: the loops start from the input the wheels had and the setpoint from the motion
    // the wheels measure, so closing the loop does not jolt the robot.
    s.integral = s.input;
    s.setpoint = in_frame(forward_kinematics(law.params, wheel_speed_rad_s), VelocityFrame::body, frame, theta);
    s.setpoint_frame = frame;
    s.loop_closed = 1;
  }
  s.setpoint = in_frame(s.setpoint, s.setpoint_frame, frame, theta);
  s.setpoint_frame = frame;
  s.setpoint = ramp(s.setpoint, command, c.max_accel_m_s2 * T, c.max_angular_accel_rad_s2 * T);

  const Vec3 body = in_frame(s.setpoint, frame, VelocityFrame::body, theta);
  s.target_rad_s = inverse_kinematics(law.params, body);

  const Vec3 before = s.input;
  s.saturated = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const double error = s.target_rad_s[i] - wheel_speed_rad_s[i];
    const double integrated = s.integral[i] + law.ki * T * error;
    const double demand = law.kp * error + integrated;
    // Conditional integration: while the output is at its limit and the error would push it
    // further, the integrator holds, so it has nothing to unwind when the limit is released.
    if (std::abs(demand) > law.limit && demand * error > 0) {
      const double held = law.kp * error + s.integral[i];
      if (std::abs(held) > law.limit) s.saturated |= 1 << i;
      s.input[i] = std::clamp(held, -law.limit, law.limit);
    } else {
      s.integral[i] = std::clamp(integrated, -law.limit, law.limit);
      if (std::abs(demand) > law.limit) s.saturated |= 1 << i;
      s.input[i] = std::clamp(demand, -law.limit, law.limit);
    }
  }
  return s.input != before;
}

}  // namespace twomr::sim
