#pragma once
// The Newton-Euler TWOMR (docs/model.md "Newton-Euler reference", world frame). Private to twomr_sim;
// the rest of twomr reaches it through make_robot_model(ModelKind::newton_euler, ...).
#include <memory>

#include "twomr/robot/robot.hpp"

namespace twomr::sim {

// Takes validated parameters (make_robot_model validates them).
std::unique_ptr<RobotModel> make_newton_euler_robot(Drive drive, const RobotParams& params);

}  // namespace twomr::sim
