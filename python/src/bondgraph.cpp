// twomr._twomr._bondgraph_simulate: any bond graph run in process (python/twomr/_bondgraph.py
// wraps it as twomr.bondgraph_simulate). The spec is read by the same code as bondgraph.simulate's
// and twomr-sim bondgraph run's (twomr/scenario/bond_graph_run.hpp), so errors name the same fields
// and the numbers are bit for bit theirs. The GIL is released while the graph compiles and runs.
#include <pybind11/pybind11.h>

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "convert.hpp"
#include "twomr/scenario/bond_graph_run.hpp"

namespace py = pybind11;

namespace twomr::python {

namespace {

// The result as JSON text: its arrays become NumPy arrays on the Python side.
std::string bondgraph_simulate(py::handle spec_value) {
  const nlohmann::json document = to_json(spec_value, "");
  sim::BondGraphRunSpec spec = sim::parse_bond_graph_run(document);
  std::string text;
  {
    py::gil_scoped_release nogil;
    sim::BondGraphRun run(std::move(spec));
    text = sim::to_json(run.run()).dump();
  }
  return text;
}

}  // namespace

void register_bondgraph(py::module_& m) {
  m.def("_bondgraph_simulate", &bondgraph_simulate, py::arg("spec"),
        "_bondgraph_simulate(spec: dict) -> str: the run's result as JSON text (use twomr.bondgraph_simulate).");
}

}  // namespace twomr::python
