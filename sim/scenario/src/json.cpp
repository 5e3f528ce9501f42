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
  const double t_s = reader.required("t").at_least(0);
  if (std::optional<Command> closed = parse_closed_loop_command(reader)) {
    for (const char* input : {"torque", "voltage"}) {
      if (reader.contains(input)) {
        throw InputError(reader.field(input), "a command sets one of torque, voltage, velocity or waypoints");
      }
    }
    reader.finish();
    closed->t_s = t_s;
    return *closed;
  }
  Command command;
  command.t_s = t_s;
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
  if (auto value = reader.find("controller")) spec.controller = parse_controller(*value);
  if (auto value = reader.find("commands")) {
    for (const JsonValue& command : value->elements("commands")) spec.commands.push_back(parse_command(command, spec.drive));
  }
  reader.finish();
  // The values of the parameters (unknown names, sign, finiteness) are checked against the preset.
  resolve_robot_params(spec.preset, spec.params, path);
  return spec;
}

std::optional<Command> parse_closed_loop_command(JsonReader& reader) {
  auto velocity = reader.find("velocity");
  auto waypoints = reader.find("waypoints");
  if (velocity && waypoints) {
    throw InputError(reader.field("waypoints"), "a command sets one of torque, voltage, velocity or waypoints");
  }
  if (velocity) {
    Command command;
    command.kind = CommandKind::velocity;
    command.value = velocity->numbers<3>();
    if (auto frame = reader.find("frame")) {
      command.frame = static_cast<VelocityFrame>(frame->one_of({"body", "world"}, "frame"));
    }
    return command;
  }
  if (waypoints) {
    Command command;
    command.kind = CommandKind::waypoints;
    const std::vector<JsonValue> points = waypoints->elements("waypoints");
    if (points.empty()) {
      throw InputError(waypoints->path(), waypoints->path() + " must hold at least one [x, y] or [x, y, theta] (m, m, rad)");
    }
    for (const JsonValue& point : points) {
      const std::vector<JsonValue> xyt = point.elements("waypoint coordinates");
      if (xyt.size() != 2 && xyt.size() != 3) {
        throw InputError(point.path(), point.path() + " must be [x, y] or [x, y, theta] (m, m, rad), got " +
                                           std::to_string(xyt.size()) + " numbers");
      }
      Waypoint w;
      w.x_m = xyt[0].number();
      w.y_m = xyt[1].number();
      if (xyt.size() == 3) {
        w.theta_rad = xyt[2].number();
        w.has_theta = 1;
      }
      command.waypoints.push_back(w);
    }
    if (auto speed = reader.find("speed")) command.speed_m_s = speed->positive();
    if (auto tolerance = reader.find("tolerance")) command.tolerance_m = tolerance->positive();
    return command;
  }
  return std::nullopt;
}

ControllerConfig parse_controller(const JsonValue& value) {
  JsonReader reader(value);
  ControllerConfig c;
  c.control_period_s = reader.optional<double>("control_period_s", c.control_period_s);
  c.bandwidth_rad_s = reader.optional<double>("bandwidth_rad_s", c.bandwidth_rad_s);
  c.damping = reader.optional<double>("damping", c.damping);
  c.kp = reader.optional<double>("kp");
  c.ki = reader.optional<double>("ki");
  c.max_accel_m_s2 = reader.optional<double>("max_accel_m_s2", c.max_accel_m_s2);
  c.max_angular_accel_rad_s2 = reader.optional<double>("max_angular_accel_rad_s2", c.max_angular_accel_rad_s2);
  c.timeout_s = reader.optional<double>("timeout_s", c.timeout_s);
  c.heading_gain_1_s = reader.optional<double>("heading_gain_1_s", c.heading_gain_1_s);
  c.max_omega_rad_s = reader.optional<double>("max_omega_rad_s", c.max_omega_rad_s);
  c.approach_gain_1_s = reader.optional<double>("approach_gain_1_s", c.approach_gain_1_s);
  c.heading_tolerance_rad = reader.optional<double>("heading_tolerance_rad", c.heading_tolerance_rad);
  reader.finish();
  c.validate(value.path());
  return c;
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
