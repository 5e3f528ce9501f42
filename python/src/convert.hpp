#pragma once
// Python values <-> the simulation's types. Input goes through nlohmann::json so that the
// library's own parse functions validate it exactly as they do for the server and twomr-sim.
#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "twomr/scenario/simulation.hpp"

namespace twomr::python {

namespace py = pybind11;

// None, bool, int, float, str, dict (str keys), list, tuple and NumPy arrays and scalars, to the
// JSON value they would be in a scenario file. Anything else is an InputError naming its path
// ("robots[0].pose[2]"), built as the library builds paths: "a.b" for keys, "a[2]" for items.
nlohmann::json to_json(py::handle value, const std::string& path);

// Three finite numbers, as a command's torque or voltage; errors name `field` ("torque[1]").
sim::Vec3 to_vec3(py::handle value, const std::string& field);

// A finite number; errors name `field`.
double to_number(py::handle value, const std::string& field);

// One robot state as a dict with the members of the protocol's robot state (protocol's
// for_each_member, so the list is written once):
// vectors as NumPy arrays of shape (3,), energy as a dict of three floats.
py::dict state_dict(const sim::RobotState& state);

// A column copied into a new array of shape (n,).
py::array_t<double> column(const std::vector<double>& values);

}  // namespace twomr::python
