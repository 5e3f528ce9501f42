// Temporary until the bond-graph engine lands (same session): the factory reports it plainly.
#include "twomr/sim/twomr_bond_graph.hpp"

#include <stdexcept>

namespace twomr::sim {

std::unique_ptr<RobotModel> make_bond_graph_robot(Drive, const RobotParams&) {
  throw std::logic_error("not implemented yet: bond-graph robot");
}
nlohmann::json describe_twomr_bond_graph(Drive, const RobotParams&) {
  throw std::logic_error("not implemented yet: bond-graph robot");
}

}  // namespace twomr::sim
