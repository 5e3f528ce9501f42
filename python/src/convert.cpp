#include "convert.hpp"

#include <climits>
#include <cmath>
#include <type_traits>

#include "twomr/core/errors.hpp"
#include "twomr/protocol/shapes.hpp"

namespace twomr::python {
namespace {

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string type_name(py::handle value) {
  return py::str(py::type::handle_of(value).attr("__name__")).cast<std::string>();
}

std::string described(const std::string& path) { return path.empty() ? std::string("value") : path; }

bool is_numpy_value(py::handle value) {
  // NumPy is optional: without it loaded, no value can be one of its types.
  const py::dict modules = py::module_::import("sys").attr("modules");
  if (!modules.contains("numpy")) return false;
  const py::module_ numpy = modules["numpy"];
  return py::isinstance(value, numpy.attr("ndarray")) || py::isinstance(value, numpy.attr("generic"));
}

nlohmann::json integer_to_json(py::handle value) {
  int overflow = 0;
  const long long as_signed = PyLong_AsLongLongAndOverflow(value.ptr(), &overflow);
  if (overflow == 0) {
    if (as_signed == -1 && PyErr_Occurred()) throw py::error_already_set();
    return as_signed;
  }
  if (overflow > 0) {
    const unsigned long long as_unsigned = PyLong_AsUnsignedLongLong(value.ptr());
    if (!PyErr_Occurred()) return as_unsigned;
    PyErr_Clear();
  }
  // Beyond 64 bits a JSON parser reads an integer literal as a double; so does this.
  const double as_double = PyLong_AsDouble(value.ptr());
  if (as_double == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    return value > py::int_(0) ? HUGE_VAL : -HUGE_VAL;
  }
  return as_double;
}

}  // namespace

nlohmann::json to_json(py::handle value, const std::string& path) {
  if (value.is_none()) return nullptr;
  // bool before int: Python's bool is an int.
  if (PyBool_Check(value.ptr())) return value.ptr() == Py_True;
  if (PyLong_Check(value.ptr())) return integer_to_json(value);
  if (PyFloat_Check(value.ptr())) return PyFloat_AsDouble(value.ptr());
  if (PyUnicode_Check(value.ptr())) return value.cast<std::string>();
  if (PyDict_Check(value.ptr())) {
    nlohmann::json object = nlohmann::json::object();
    for (const auto& [key, item] : value.cast<py::dict>()) {
      if (!PyUnicode_Check(key.ptr())) {
        throw sim::InputError(path, described(path) + " has a key of type " + type_name(key) +
                                        " (" + py::repr(key).cast<std::string>() + "): keys must be strings");
      }
      const std::string name = key.cast<std::string>();
      object[name] = to_json(item, join(path, name));
    }
    return object;
  }
  if (PyList_Check(value.ptr()) || PyTuple_Check(value.ptr())) {
    nlohmann::json array = nlohmann::json::array();
    std::size_t index = 0;
    for (const py::handle item : value) {
      array.push_back(to_json(item, path + "[" + std::to_string(index) + "]"));
      ++index;
    }
    return array;
  }
  if (is_numpy_value(value)) return to_json(value.attr("tolist")(), path);
  throw sim::InputError(path, described(path) + " must be a number, string, bool, None, dict or list, not " +
                                  type_name(value));
}

double to_number(py::handle value, const std::string& field) {
  const nlohmann::json j = to_json(value, field);
  if (!j.is_number()) throw sim::InputError(field, field + " must be a number, not " + std::string(j.type_name()));
  const double number = j.get<double>();
  if (!std::isfinite(number)) throw sim::InputError(field, field + " must be finite");
  return number;
}

sim::Vec3 to_vec3(py::handle value, const std::string& field) {
  const nlohmann::json j = to_json(value, field);
  if (!j.is_array() || j.size() != 3) throw sim::InputError(field, field + " must be an array of 3 numbers");
  sim::Vec3 result{};
  for (std::size_t k = 0; k < 3; ++k) {
    const std::string item = field + "[" + std::to_string(k) + "]";
    if (!j[k].is_number()) {
      throw sim::InputError(item, item + " must be a number, not " + std::string(j[k].type_name()));
    }
    result[k] = j[k].get<double>();
    if (!std::isfinite(result[k])) throw sim::InputError(item, item + " must be finite");
  }
  return result;
}

py::array_t<double> column(const std::vector<double>& values) {
  py::array_t<double> array(static_cast<py::ssize_t>(values.size()));
  std::copy(values.begin(), values.end(), array.mutable_data());
  return array;
}

py::dict state_dict(const sim::RobotState& state) {
  py::dict out;
  protocol::for_each_member(state, [&out](const char* key, const auto& value) {
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, sim::EnergyState>) {
      py::dict energy;
      protocol::for_each_member(value, [&energy](const char* name, double joules) { energy[name] = joules; });
      out[key] = std::move(energy);
    } else if constexpr (std::is_same_v<T, sim::Vec3>) {
      py::array_t<double> array(3);
      std::copy(value.begin(), value.end(), array.mutable_data());
      out[key] = std::move(array);
    } else {
      out[key] = value;
    }
  });
  return out;
}

}  // namespace twomr::python
