#pragma once
// The TWOMR's kinematics (docs/model.md "Geometry"): rim speeds from the body velocity and back,
// and the rotation between body and world frames. Pure functions of the parameters; the drive
// directions are the exact constants of the model (+-1, +-1/2, +-sqrt(3)/2), as in the models.
#include "twomr/robot/robot.hpp"

namespace twomr::sim {

// Wheel-shaft speeds phi_dot_i (rad/s) that roll without slip at the body velocity
// [vx m/s, vy m/s, omega rad/s] (body frame): r_w phi_dot_i = d_i . v + L omega.
Vec3 inverse_kinematics(const RobotParams& params, const Vec3& body_velocity);
// The body velocity [vx, vy, omega] (body frame) of the wheel-shaft speeds (rad/s), as if no wheel slipped.
Vec3 forward_kinematics(const RobotParams& params, const Vec3& wheel_speed_rad_s);
// [vx, vy, omega] between frames for a heading theta (rad); omega is the same in both.
Vec3 world_to_body(const Vec3& world_velocity, double theta_rad);
Vec3 body_to_world(const Vec3& body_velocity, double theta_rad);
// The angle in (-pi, pi] equal to angle_rad modulo 2 pi.
double wrap_angle(double angle_rad);

}  // namespace twomr::sim
