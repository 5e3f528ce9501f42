// docs/protocol.md "Data shapes" <-> twomr::sim types. Reading takes user input, so every field is
// fetched by name, type-checked and range-checked here, and every error names its field by path.
#include "twomr/scenario/json.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <set>
#include <sstream>
#include <type_traits>

namespace twomr::sim {
namespace {

using nlohmann::json;

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

std::string type_name(const json& j) { return j.type_name(); }

void require_object(const json& j, const std::string& path) {
  if (!j.is_object()) {
    throw InputError(path, (path.empty() ? std::string("value") : path) + " must be an object, not " +
                               type_name(j));
  }
}

void reject_unknown_keys(const json& j, const std::string& path, std::initializer_list<const char*> known) {
  for (const auto& [key, value] : j.items()) {
    bool ok = false;
    for (const char* name : known) ok = ok || key == name;
    if (!ok) {
      std::string list;
      for (const char* name : known) list += (list.empty() ? "" : ", ") + std::string(name);
      throw InputError(join(path, key), "unknown field '" + key + "' (expected one of: " + list + ")");
    }
  }
}

double read_number(const json& j, const std::string& field) {
  if (!j.is_number()) throw InputError(field, field + " must be a number, not " + type_name(j));
  const double value = j.get<double>();
  if (!std::isfinite(value)) throw InputError(field, field + " must be finite");
  return value;
}

double read_positive(const json& j, const std::string& field) {
  const double value = read_number(j, field);
  if (!(value > 0)) throw InputError(field, field + " must be > 0");
  return value;
}

std::string read_string(const json& j, const std::string& field) {
  if (!j.is_string()) throw InputError(field, field + " must be a string, not " + type_name(j));
  return j.get<std::string>();
}

std::array<double, 3> read_triple(const json& j, const std::string& field) {
  if (!j.is_array() || j.size() != 3) {
    throw InputError(field, field + " must be an array of 3 numbers");
  }
  std::array<double, 3> result{};
  for (std::size_t k = 0; k < 3; ++k) result[k] = read_number(j[k], field + "[" + std::to_string(k) + "]");
  return result;
}

const json& required(const json& j, const std::string& path, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) throw InputError(join(path, key), join(path, key) + " is required");
  return *it;
}

Command parse_command(const json& j, const std::string& path, Drive drive) {
  require_object(j, path);
  reject_unknown_keys(j, path, {"t", "torque", "voltage"});
  Command command;
  command.t_s = read_number(required(j, path, "t"), join(path, "t"));
  if (command.t_s < 0) throw InputError(join(path, "t"), join(path, "t") + " must be >= 0");
  const std::string wanted = to_string(drive);
  const std::string other = drive == Drive::torque ? "voltage" : "torque";
  if (j.contains(other)) {
    throw InputError(join(path, other), "this robot has " + wanted + " drive: its commands take \"" +
                                            wanted + "\", not \"" + other + "\"");
  }
  command.value = read_triple(required(j, path, wanted.c_str()), join(path, wanted));
  return command;
}

SimulationConfig parse_config_fields(const json& j, const std::string& path) {
  SimulationConfig config;
  if (const auto it = j.find("name"); it != j.end()) config.name = read_string(*it, join(path, "name"));
  if (const auto it = j.find("sample_dt"); it != j.end()) {
    config.sample_dt_s = read_positive(*it, join(path, "sample_dt"));
  }
  if (const auto it = j.find("solver"); it != j.end()) config.solver = parse_solver(*it, join(path, "solver"));
  const json& robots = required(j, path, "robots");
  const std::string robots_path = join(path, "robots");
  if (!robots.is_array()) throw InputError(robots_path, robots_path + " must be an array of robot specs");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const std::string robot_path = robots_path + "[" + std::to_string(i) + "]";
    RobotSpec spec = parse_robot_spec(robots[i], robot_path);
    if (!ids.insert(spec.id).second) {
      throw InputError(robot_path + ".id", "duplicate robot id '" + spec.id + "'");
    }
    config.robots.push_back(std::move(spec));
  }
  return config;
}

}  // namespace

RobotSpec parse_robot_spec(const json& j, const std::string& path) {
  require_object(j, path);
  reject_unknown_keys(j, path, {"id", "preset", "params", "pose", "drive", "model", "commands"});
  RobotSpec spec;
  spec.id = read_string(required(j, path, "id"), join(path, "id"));
  if (spec.id.empty()) throw InputError(join(path, "id"), "robot id must not be empty");
  if (const auto it = j.find("preset"); it != j.end()) {
    spec.preset = read_string(*it, join(path, "preset"));
    try {
      preset(spec.preset);
    } catch (const InputError& e) {
      throw InputError(join(path, "preset"), e.what());
    }
  }
  if (const auto it = j.find("params"); it != j.end()) {
    const std::string params_path = join(path, "params");
    require_object(*it, params_path);
    const auto& known = RobotParams::names();
    for (const auto& [name, value] : it->items()) {
      const std::string field = params_path + "." + name;
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        throw InputError(field, "unknown robot parameter '" + name + "'");
      }
      spec.params[name] = read_number(value, field);
    }
  }
  if (const auto it = j.find("pose"); it != j.end()) spec.pose = read_triple(*it, join(path, "pose"));
  if (const auto it = j.find("drive"); it != j.end()) {
    const std::string field = join(path, "drive");
    try {
      spec.drive = parse_drive(read_string(*it, field));
    } catch (const InputError& e) {
      throw InputError(field, e.what());
    }
  }
  if (const auto it = j.find("model"); it != j.end()) {
    const std::string field = join(path, "model");
    try {
      spec.model = parse_model_kind(read_string(*it, field));
    } catch (const InputError& e) {
      throw InputError(field, e.what());
    }
  }
  if (const auto it = j.find("commands"); it != j.end()) {
    const std::string commands_path = join(path, "commands");
    if (!it->is_array()) throw InputError(commands_path, commands_path + " must be an array of commands");
    for (std::size_t k = 0; k < it->size(); ++k) {
      spec.commands.push_back(parse_command((*it)[k], commands_path + "[" + std::to_string(k) + "]", spec.drive));
    }
  }
  // The parameter values themselves (sign, finiteness) are checked where they meet the preset.
  RobotParams params = preset(spec.preset);
  for (const auto& [name, value] : spec.params) params.set(name, value);
  params.validate(join(path, "params") + ".");
  return spec;
}

SolverOptions parse_solver(const json& j, const std::string& path) {
  require_object(j, path);
  reject_unknown_keys(j, path, {"rtol", "atol", "max_step", "max_num_steps", "analytic_jacobian"});
  SolverOptions options;
  if (const auto it = j.find("rtol"); it != j.end()) options.rtol = read_positive(*it, join(path, "rtol"));
  if (const auto it = j.find("atol"); it != j.end()) options.atol = read_positive(*it, join(path, "atol"));
  if (const auto it = j.find("max_step"); it != j.end() && !it->is_null()) {
    options.max_step_s = read_positive(*it, join(path, "max_step"));
  }
  if (const auto it = j.find("max_num_steps"); it != j.end()) {
    const std::string field = join(path, "max_num_steps");
    if (!it->is_number_integer() || it->get<long long>() <= 0) {
      throw InputError(field, field + " must be a positive integer");
    }
    options.max_num_steps = static_cast<long>(it->get<long long>());
  }
  if (const auto it = j.find("analytic_jacobian"); it != j.end()) {
    const std::string field = join(path, "analytic_jacobian");
    if (!it->is_boolean()) throw InputError(field, field + " must be true or false");
    options.analytic_jacobian = it->get<bool>();
  }
  return options;
}

SimulationConfig parse_simulation_config(const json& j, const std::string& path) {
  require_object(j, path);
  reject_unknown_keys(j, path, {"name", "robots", "sample_dt", "solver"});
  return parse_config_fields(j, path);
}

Scenario parse_scenario(const json& j) {
  require_object(j, "");
  reject_unknown_keys(j, "", {"name", "description", "duration", "robots", "sample_dt", "solver"});
  if (const auto it = j.find("description"); it != j.end()) read_string(*it, "description");
  Scenario scenario;
  scenario.config = parse_config_fields(j, "");
  scenario.duration_s = read_positive(required(j, "", "duration"), "duration");
  return scenario;
}

json to_json(const RobotState& state) {
  json out = json::object();
  for_each_member(state, [&out](const char* key, const auto& value) {
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, EnergyState>) {
      json& energy = out[key] = json::object();
      for_each_member(value, [&energy](const char* name, double joules) { energy[name] = joules; });
    } else {
      out[key] = value;
    }
  });
  return out;
}

json to_json(const Trajectory& trajectory) {
  return json{{"id", trajectory.id},
              {"t", trajectory.t_s},
              {"x", trajectory.x_m},
              {"y", trajectory.y_m},
              {"theta", trajectory.theta_rad},
              {"vx", trajectory.vx_m_s},
              {"vy", trajectory.vy_m_s},
              {"omega", trajectory.omega_rad_s},
              {"wheel_speed", trajectory.wheel_speed_rad_s}};
}

json to_json(const ScenarioResult& result, bool with_trajectories) {
  json robots = json::array();
  for (const RobotState& state : result.final_states) robots.push_back(to_json(state));
  json out{{"name", result.name}, {"t", result.t_s}, {"robots", std::move(robots)}};
  if (with_trajectories) {
    json trajectories = json::array();
    for (const Trajectory& trajectory : result.trajectories) trajectories.push_back(to_json(trajectory));
    out["trajectories"] = std::move(trajectories);
  }
  return out;
}

json to_json(const RobotParams& params) {
  json out = json::object();
  for (const std::string& name : RobotParams::names()) out[name] = params.get(name);
  return out;
}

}  // namespace twomr::sim
