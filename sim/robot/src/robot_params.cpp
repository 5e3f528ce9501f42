// RobotParams by name (docs/model.md "Parameters"), presets, and the drive / model-kind names users type.
#include <cmath>
#include <utility>

#include "twomr/core/format.hpp"
#include "twomr/robot/robot.hpp"

namespace twomr::sim {
namespace {

struct ParamInfo {
  const char* name;
  double RobotParams::*member;
  bool may_be_zero;  // docs/model.md "Parameters": beta_*, Bm and Jw may be zero, all others must be > 0
};

// The order of docs/model.md "Parameters"; names() and to_map() follow it.
constexpr ParamInfo kParams[] = {
    {"m", &RobotParams::m, false},           {"Iz", &RobotParams::Iz, false},
    {"L", &RobotParams::L, false},           {"mu_w", &RobotParams::mu_w, false},
    {"mu_r", &RobotParams::mu_r, false},     {"g", &RobotParams::g, false},
    {"k_slip", &RobotParams::k_slip, false}, {"rw", &RobotParams::rw, false},
    {"N", &RobotParams::N, false},           {"Jm", &RobotParams::Jm, false},
    {"Jw", &RobotParams::Jw, true},          {"Bm", &RobotParams::Bm, true},
    {"La", &RobotParams::La, false},         {"Ra", &RobotParams::Ra, false},
    {"kt", &RobotParams::kt, false},         {"beta_x", &RobotParams::beta_x, true},
    {"beta_y", &RobotParams::beta_y, true},  {"beta_w", &RobotParams::beta_w, true},
    {"V_max", &RobotParams::V_max, false},   {"I_max", &RobotParams::I_max, false},
};

const ParamInfo* find_param(const std::string& name) {
  for (const ParamInfo& info : kParams) {
    if (name == info.name) return &info;
  }
  return nullptr;
}

[[noreturn]] void throw_unknown(const std::string& name) {
  throw InputError(name, unknown_name_message("robot parameter", name, RobotParams::names()));
}

}  // namespace

const std::vector<std::string>& RobotParams::names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> result;
    for (const ParamInfo& info : kParams) result.emplace_back(info.name);
    return result;
  }();
  return names;
}

double RobotParams::get(const std::string& name) const {
  const ParamInfo* info = find_param(name);
  if (info == nullptr) throw_unknown(name);
  return this->*(info->member);
}

void RobotParams::set(const std::string& name, double value) {
  const ParamInfo* info = find_param(name);
  if (info == nullptr) throw_unknown(name);
  this->*(info->member) = value;
}

std::map<std::string, double> RobotParams::to_map() const {
  std::map<std::string, double> result;
  for (const ParamInfo& info : kParams) result.emplace(info.name, this->*(info.member));
  return result;
}

void RobotParams::validate(const std::string& field_prefix) const {
  for (const ParamInfo& info : kParams) {
    const double value = this->*(info.member);
    const std::string field = field_prefix + info.name;
    if (!std::isfinite(value)) {
      throw InputError(field, std::string("parameter ") + info.name + " must be finite (got " +
                                  format_number(value) + ")");
    }
    if (info.may_be_zero ? value < 0 : value <= 0) {
      throw InputError(field, std::string("parameter ") + info.name + " must be " +
                                  (info.may_be_zero ? "zero or positive" : "positive") + " (got " +
                                  format_number(value) + ")");
    }
  }
}

const std::map<std::string, RobotParams>& presets() {
  // RobotParams' default member values are the "paper" preset of docs/model.md "Parameters".
  static const std::map<std::string, RobotParams> table = {{"paper", RobotParams{}}};
  return table;
}

const RobotParams& preset(const std::string& name) {
  const auto& table = presets();
  const auto it = table.find(name);
  if (it == table.end()) {
    std::vector<std::string> known;
    for (const auto& entry : table) known.push_back(entry.first);
    throw InputError("preset", unknown_name_message("preset", name, known));
  }
  return it->second;
}

ValidRobotParams ValidRobotParams::check(const RobotParams& params, const std::string& field_prefix) {
  params.validate(field_prefix);
  return ValidRobotParams(params);
}

ValidRobotParams resolve_robot_params(const std::string& preset_name, const std::map<std::string, double>& overrides,
                                      const std::string& path) {
  const std::string prefix = path.empty() ? "" : path + ".";
  RobotParams params;
  try {
    params = preset(preset_name);
  } catch (const InputError& e) {
    throw e.within(path);
  }
  for (const auto& [name, value] : overrides) {
    try {
      params.set(name, value);
    } catch (const InputError& e) {
      throw e.within(prefix + "params");
    }
  }
  return ValidRobotParams::check(params, prefix + "params.");
}

const std::vector<std::string>& drive_names() {
  static const std::vector<std::string> names = {"torque", "voltage"};
  return names;
}

const std::vector<std::string>& model_kind_names() {
  static const std::vector<std::string> names = {"bond-graph", "newton-euler"};
  return names;
}

Drive parse_drive(const std::string& text) {
  if (text == "torque") return Drive::torque;
  if (text == "voltage") return Drive::voltage;
  throw InputError("drive", unknown_name_message("drive", text, drive_names()));
}

ModelKind parse_model_kind(const std::string& text) {
  if (text == "bond-graph") return ModelKind::bond_graph;
  if (text == "newton-euler") return ModelKind::newton_euler;
  throw InputError("model", unknown_name_message("model", text, model_kind_names()));
}

std::string to_string(Drive drive) { return drive_names()[drive == Drive::torque ? 0 : 1]; }

std::string to_string(ModelKind kind) { return model_kind_names()[kind == ModelKind::bond_graph ? 0 : 1]; }

}  // namespace twomr::sim
