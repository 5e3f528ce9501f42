// Scenario files and simulation configs from JSON, through core's JsonReader: every field is
// fetched by name, type- and range-checked, and every error names its field by path.
#include "twomr/scenario/json.hpp"

#include <set>
#include <string_view>

#include "twomr/core/json_reader.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

Command parse_command(const JsonValue& value, Drive drive) {
  JsonReader reader(value);
  // sim.command's time is "at"; a command in a spec holds from "t".
  reader.alias("at", "t", "a command in a robot spec starts at its time t (s)");
  Command command;
  command.t_s = reader.required("t").at_least(0);
  // Literals: the reader keeps its keys as views.
  const std::string_view wanted = drive == Drive::torque ? "torque" : "voltage";
  const std::string_view other = drive == Drive::torque ? "voltage" : "torque";
  if (reader.contains(other)) {
    const std::string w(wanted), o(other);
    throw InputError(reader.field(other), "this robot has " + w + " drive: its commands take \"" + w + "\", not \"" +
                                              o + "\" (or set \"drive\": \"" + o + "\")");
  }
  reader.known(other);
  command.value = reader.required(wanted).numbers<3>();
  reader.finish();
  return command;
}

SimulationConfig parse_config_fields(JsonReader& reader) {
  reader.alias("dt", "sample_dt", "samples are taken every sample_dt seconds");
  SimulationConfig config;
  config.name = reader.optional<std::string>("name", "");
  if (auto value = reader.find("sample_dt")) config.sample_dt_s = value->positive();
  if (auto value = reader.find("solver")) config.solver = parse_solver(value->json(), value->path());
  if (auto value = reader.find("checkpoint_interval")) config.checkpoint_interval_s = value->at_least(0);
  std::set<std::string> ids;
  for (const JsonValue& robot : reader.required("robots").elements("robot specs")) {
    RobotSpec spec = parse_robot_spec(robot.json(), robot.path());
    if (!ids.insert(spec.id).second) {
      throw InputError(robot.path() + ".id", "duplicate robot id '" + spec.id + "': ids name robots, so each must be unique");
    }
    config.robots.push_back(std::move(spec));
  }
  return config;
}

}  // namespace

RobotSpec parse_robot_spec(const json& j, const std::string& path) {
  JsonReader reader(j, path, "robot spec");
  RobotSpec spec;
  spec.id = reader.required("id").nonempty_string();
  if (auto value = reader.find("preset")) spec.preset = value->string();
  if (auto value = reader.find("params")) {
    JsonReader params(*value);
    for (const auto& [name, number] : value->json().items()) {
      spec.params[name] = JsonValue(number, params.field(name)).number();
    }
  }
  if (auto value = reader.find("pose")) spec.pose = value->numbers<3>();
  if (auto value = reader.find("drive")) spec.drive = static_cast<Drive>(value->one_of(drive_names(), "drive"));
  if (auto value = reader.find("model")) {
    spec.model = static_cast<ModelKind>(value->one_of(model_kind_names(), "model"));
  }
  if (auto value = reader.find("commands")) {
    for (const JsonValue& command : value->elements("commands")) spec.commands.push_back(parse_command(command, spec.drive));
  }
  reader.finish();
  // The values of the parameters (unknown names, sign, finiteness) are checked against the preset.
  resolve_robot_params(spec.preset, spec.params, path);
  return spec;
}

SolverOptions parse_solver(const json& j, const std::string& path) {
  JsonReader reader(j, path);
  SolverOptions options;
  options.rtol = reader.optional<double>("rtol", options.rtol);
  options.atol = reader.optional<double>("atol", options.atol);
  if (auto value = reader.find("max_step"); value && !value->json().is_null()) options.max_step_s = value->number();
  if (auto value = reader.find("max_num_steps")) options.max_num_steps = static_cast<long>(value->integer());
  options.analytic_jacobian = reader.optional<bool>("analytic_jacobian", options.analytic_jacobian);
  reader.finish();
  try {
    ValidSolverOptions::check(options);
  } catch (const InputError& e) {
    throw e.within(path);
  }
  return options;
}

SimulationConfig parse_simulation_config(const json& j, const std::string& path) {
  JsonReader reader(j, path, "simulation config");
  SimulationConfig config = parse_config_fields(reader);
  reader.finish();
  return config;
}

Scenario parse_scenario(const json& j) {
  JsonReader reader(j, "", "scenario");
  if (auto value = reader.find("description")) value->string();
  Scenario scenario;
  scenario.config = parse_config_fields(reader);
  scenario.duration_s = reader.required("duration").positive();
  reader.finish();
  return scenario;
}

}  // namespace twomr::sim
