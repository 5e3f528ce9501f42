#pragma once
// Engine internals shared by the bond-graph sources; not part of the public API.
#include <functional>
#include <memory>
#include <string>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim::detail {

struct CustomLaw {
  std::function<double(double)> phi;
  std::function<double(double)> dphi_df;
};
std::shared_ptr<const CustomLaw> find_resistor_law(const std::string& name);

// 1 for one-ports, 2 for two-ports, -1 for junctions.
int port_count(ElementKind kind);
// "elements.NAME.FIELD": how errors name an element's field.
std::string element_field(const Element& e, const std::string& field);

}  // namespace twomr::sim::detail
