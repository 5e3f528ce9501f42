#pragma once
// The robot's firmware (docs/model.md "Control"): a discrete controller that runs at exact ticks
// k * control_period_s with zero-order hold, as a motor-control board does. At every tick it
// updates the odometry from the wheel speeds (dead reckoning through the forward kinematics), turns
// the velocity command or the path it follows into an acceleration-limited body velocity, that into
// wheel-speed targets through the inverse kinematics, and runs one PI loop per wheel on the wheel
// speed, its output (voltage or wheel torque, per the drive) clipped to the actuator limits with
// conditional integration against wind-up. Raw torque or voltage commands bypass the loops and are
// clipped the same way, as a motor driver clips them.
//
// ControlLaw is the constant part (gains, limits, kinematics); ControlState is everything that
// changes, one plain struct of numbers (and the active path), so that it can be copied for a
// roll-back, exported and compared as a whole. Every function here is pure: state in, state out.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "twomr/robot/robot.hpp"

namespace twomr::sim {

// What a robot spec's "controller" sets (docs/protocol.md "Controller"); units in the names.
// Unset gains are designed from the parameters (docs/model.md "Control": a second-order loop of
// natural frequency bandwidth_rad_s and damping ratio damping on the wheel's translation inertia).
struct ControllerConfig {
  double control_period_s = 0.005;            // tick interval; ticks at exact k * period
  double bandwidth_rad_s = 30;                 // designed natural frequency of each wheel loop
  double damping = 1.0;                        // designed damping ratio
  std::optional<double> kp;                    // proportional gain (V or N m per rad/s), overrides the design
  std::optional<double> ki;                    // integral gain (V or N m per rad), overrides the design
  double max_accel_m_s2 = 0.5;                 // limit on the body velocity target's rate; 0: none
  double max_angular_accel_rad_s2 = 3.0;       // limit on the yaw rate target's rate; 0: none
  double timeout_s = 0;                        // stop when no velocity command came for this long; 0: never
  double heading_gain_1_s = 4.0;               // path follower: yaw rate per rad of heading error
  double max_omega_rad_s = 2.0;                // path follower: largest yaw rate it asks for
  double approach_gain_1_s = 2.0;              // path follower: speed per m of distance to the last waypoint
  double heading_tolerance_rad = 0.05;         // path follower: heading error allowed at a last waypoint with theta

  // Throws InputError naming the field under `path` ("robots[0].controller.kp").
  void validate(const std::string& path) const;
};

enum class ControlMode : std::int32_t { open_loop = 0, velocity = 1, path = 2 };
enum class VelocityFrame : std::int32_t { body = 0, world = 1 };
const char* to_string(ControlMode mode);     // "open-loop" | "velocity" | "path"
const char* to_string(VelocityFrame frame);  // "body" | "world"

struct Waypoint {
  double x_m = 0, y_m = 0, theta_rad = 0;  // world frame
  std::int32_t has_theta = 0;              // 1: the robot turns to theta_rad on its way here
};

// The constant part: a robot's parameters, drive and controller, resolved once.
struct ControlLaw {
  RobotParams params;
  Drive drive = Drive::torque;
  ControllerConfig config;
  double kp = 0, ki = 0;   // the gains in force (drive unit per rad/s, per rad)
  double limit = 0;        // the actuator limit: V_max (V) or N kt I_max (N m)
};
// Designs the gains the config leaves unset (docs/model.md "Control").
ControlLaw make_control_law(const RobotParams& params, Drive drive, const ControllerConfig& config);

// Everything the firmware holds (docs/model.md "Control", "Odometry").
struct ControlState {
  std::int64_t next_tick = 0;              // index k of the next tick, at k * control_period_s
  ControlMode mode = ControlMode::open_loop;
  std::int32_t loop_closed = 0;            // 1 once a tick has run the loops since the last raw command
  Vec3 input{};                            // what the wheels get now, within the limits (V or N m)
  std::int32_t saturated = 0;              // bit i: wheel i's demand passed the limit (last tick or raw command)
  Vec3 integral{};                         // PI integrator of each wheel (V or N m)
  Vec3 target_rad_s{};                     // wheel-speed targets of the last tick; zero in open loop
  Vec3 setpoint{};                         // acceleration-limited velocity [vx, vy, omega] in setpoint_frame
  VelocityFrame setpoint_frame = VelocityFrame::body;
  Vec3 velocity_command{};                 // velocity mode: the command [vx m/s, vy m/s, omega rad/s]
  VelocityFrame frame = VelocityFrame::body;
  double command_t_s = 0;                  // when the last velocity or path command came
  std::int32_t timed_out = 0;              // 1: the command timed out and the robot was told to stop
  std::vector<Waypoint> path;              // path mode: the waypoints
  double path_speed_m_s = 0;
  double path_tolerance_m = 0;
  std::int64_t path_index = 0;             // the waypoint it drives to; path.size() once arrived
  double hold_heading_rad = 0;             // heading held on legs whose waypoint gives none
  double path_start_x_m = 0;               // the odometry position when the path came: where the
  double path_start_y_m = 0;               //   first leg starts (its direction sets the first corner's speed)
  Pose odometry{};                         // dead-reckoned [X m, Y m, theta rad], world frame
  Vec3 odometry_wheel_rad_s{};             // wheel speeds at the last tick (trapezoidal integration)
  std::int32_t odometry_started = 0;       // 1 after the first tick

  bool saturated_any() const { return saturated != 0; }
};

// The firmware at creation: the odometry at the initial pose, open loop with zero input.
ControlState initial_control_state(const Pose& pose);

// The time of tick k: k * control_period_s (the caller may snap it to a sample boundary).
double tick_time(const ControlLaw& law, std::int64_t k);

// Raw inputs, clipped to the actuator limits (as a motor driver does), with the saturation bits.
Vec3 clip_input(const ControlLaw& law, const Vec3& demand, std::int32_t& saturated);

// Commands, applied when they come (they act from the next tick; a raw input at once).
void command_input(const ControlLaw& law, ControlState& state, const Vec3& demand);
void command_velocity(ControlState& state, double t_s, const Vec3& velocity, VelocityFrame frame);
void command_path(ControlState& state, double t_s, std::vector<Waypoint> waypoints, double speed_m_s,
                  double tolerance_m);

// What a tick found: the path events ("waypoint", "arrived") with the waypoint's index.
struct ControlEvent {
  const char* event;
  std::int64_t index;
};

// One tick at t_s with the measured wheel speeds: odometry, then (closed loop) setpoint, targets
// and loops. Returns whether the input changed (the integrator must restart); appends events.
bool control_tick(const ControlLaw& law, ControlState& state, double t_s, const Vec3& wheel_speed_rad_s,
                  std::vector<ControlEvent>& events);

}  // namespace twomr::sim
