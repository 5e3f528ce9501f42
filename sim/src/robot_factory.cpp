// make_robot_model: the one place that turns (kind, drive, params) into a running model.
#include "newton_euler.hpp"
#include "twomr/sim/robot.hpp"
#include "twomr/sim/twomr_bond_graph.hpp"

namespace twomr::sim {

std::unique_ptr<RobotModel> make_robot_model(ModelKind kind, Drive drive, const RobotParams& params) {
  params.validate();
  switch (kind) {
    case ModelKind::newton_euler:
      return make_newton_euler_robot(drive, params);
    case ModelKind::bond_graph:
      return make_bond_graph_robot(drive, params);
  }
  throw std::invalid_argument("make_robot_model: unknown model kind");
}

}  // namespace twomr::sim
