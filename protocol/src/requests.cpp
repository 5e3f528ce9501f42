#include "twomr/protocol/requests.hpp"

#include <array>
#include <utility>

#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "twomr/core/json_reader.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/scenario/json.hpp"

namespace twomr::protocol {
namespace {

using nlohmann::json;
using sim::InputError;
using sim::JsonReader;
using sim::JsonValue;

constexpr std::array<std::pair<Method, std::string_view>, 17> kMethodNames{{
    {Method::auth, "auth"},
    {Method::server_info, "server.info"},
    {Method::model_presets, "model.presets"},
    {Method::model_describe, "model.describe"},
    {Method::sim_create, "sim.create"},
    {Method::sim_list, "sim.list"},
    {Method::sim_destroy, "sim.destroy"},
    {Method::sim_command, "sim.command"},
    {Method::sim_step, "sim.step"},
    {Method::sim_run, "sim.run"},
    {Method::sim_pause, "sim.pause"},
    {Method::sim_state, "sim.state"},
    {Method::sim_trajectory, "sim.trajectory"},
    {Method::sim_render, "sim.render"},
    {Method::sim_subscribe, "sim.subscribe"},
    {Method::sim_unsubscribe, "sim.unsubscribe"},
    {Method::scenario_run, "scenario.run"},
}};

// The params object of a request; anything else is -32602 naming "params".
JsonReader params_reader(const json& params) {
  if (!params.is_object()) {
    throw invalid_params("params", "params must be an object (params are passed by name), not " +
                                       sim::describe_json_type(params));
  }
  return JsonReader(params, "", "params");
}

// Runs `read`, turning the InputError of a reader or of twomr_sim's parsers (and any nlohmann type
// error) into -32602 naming the field; an error without a field names `fallback`.
template <class F>
auto reading(const std::string& fallback, F&& read) {
  try {
    return read();
  } catch (const sim::InputError& e) {
    throw RpcError(ErrorCode::invalid_params, e.what(), e.field().empty() ? fallback : e.field());
  } catch (const nlohmann::json::exception& e) {
    throw RpcError(ErrorCode::invalid_params, e.what(), fallback);
  }
}

ImageSize image_size(JsonReader& fields, const RequestLimits& limits) {
  ImageSize size;
  for (auto [key, target] : {std::pair{"width", &size.width_px}, std::pair{"height", &size.height_px}}) {
    const auto value = fields.find(key);
    if (!value) continue;
    const long long px = value->integer();
    if (px < 16) value->fail("must be at least 16 px (got " + std::to_string(px) + ")");
    if (px > limits.max_image_px) {
      throw limit_exceeded("max_image_px", fields.field(key) + " " + std::to_string(px) + " px is over the limit of " +
                                               std::to_string(limits.max_image_px) + " px");
    }
    *target = static_cast<int>(px);
  }
  size.width_given = fields.contains("width");
  size.height_given = fields.contains("height");
  return size;
}

// The picture's caption (docs/rendering.md): any string up to kMaxTitleBytes.
std::optional<std::string> picture_title(JsonReader& fields) {
  constexpr std::size_t kMaxTitleBytes = 1024;
  const auto value = fields.find("title");
  if (!value) return std::nullopt;
  std::string title = value->string();
  if (title.size() > kMaxTitleBytes) {
    value->fail("must be at most " + std::to_string(kMaxTitleBytes) + " bytes (got " + std::to_string(title.size()) + ")");
  }
  return title;
}

void check_robot_count(const JsonValue& robots, const RequestLimits& limits) {
  robots.elements("robot specs");
  if (robots.json().empty()) robots.fail("must hold at least one robot");
  if (robots.json().size() > limits.max_robots) {
    throw limit_exceeded("max_robots", std::to_string(robots.json().size()) + " robots is over the limit of " +
                                           std::to_string(limits.max_robots) + " per simulation");
  }
}

void check_step(double dt_s, const std::string& field, const RequestLimits& limits) {
  if (dt_s > limits.max_step_s) {
    throw limit_exceeded("max_step_s", field + " " + sim::format_number(dt_s) + " s is over the limit of " +
                                           sim::format_number(limits.max_step_s) + " s per request");
  }
}

}  // namespace

std::optional<Method> find_method(std::string_view name) {
  for (const auto& [method, text] : kMethodNames) {
    if (text == name) return method;
  }
  return std::nullopt;
}

std::string_view method_name(Method method) {
  for (const auto& [m, text] : kMethodNames) {
    if (m == method) return text;
  }
  return "?";
}

const std::vector<Method>& all_methods() {
  static const std::vector<Method> methods = [] {
    std::vector<Method> out;
    for (const auto& entry : kMethodNames) out.push_back(entry.first);
    return out;
  }();
  return methods;
}

void parse_no_params(const json& params) {
  if (params.is_array() && params.empty()) return;
  reading("params", [&] {
    params_reader(params).finish();
    return 0;
  });
}

AuthParams parse_auth(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    AuthParams out{fields.required<std::string>("token")};
    fields.finish();
    return out;
  });
}

ModelDescribeParams parse_model_describe(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    ModelDescribeParams out;
    out.preset = fields.optional<std::string>("preset", out.preset);
    if (auto drive = fields.find("drive")) out.drive = static_cast<sim::Drive>(drive->one_of(sim::drive_names(), "drive"));
    if (auto overrides = fields.find("params")) {
      JsonReader names(*overrides);
      for (const auto& [name, value] : overrides->json().items()) {
        out.params[name] = JsonValue(value, names.field(name)).number();
      }
    }
    fields.finish();
    out.resolved = sim::resolve_robot_params(out.preset, out.params).get();
    return out;
  });
}

SimCreateParams parse_sim_create(const json& params, const RequestLimits& limits) {
  return reading("robots", [&] {
    JsonReader fields = params_reader(params);
    check_robot_count(fields.required("robots"), limits);
    return SimCreateParams{sim::parse_simulation_config(params, "")};
  });
}

SimRefParams parse_sim_ref(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimRefParams out{fields.required("sim").nonempty_string()};
    fields.finish();
    return out;
  });
}

SimCommandParams parse_sim_command(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    // A command in a robot spec starts at "t"; a live one at "at".
    fields.alias("t", "at", "sim.command's time is 'at' (s); leave it out to apply the command now");
    fields.alias("time", "at", "sim.command's time is 'at' (s); leave it out to apply the command now");
    SimCommandParams out;
    out.sim = fields.required("sim").nonempty_string();
    out.robot = fields.required("robot").nonempty_string();
    const auto torque = fields.find("torque");
    const auto voltage = fields.find("voltage");
    out.closed_loop = sim::parse_closed_loop_command(fields);
    if (out.closed_loop && (torque || voltage)) {
      throw invalid_params(torque ? "torque" : "voltage", "give one of torque, voltage, velocity or waypoints");
    }
    if (torque && voltage) throw invalid_params("voltage", "give torque or voltage, not both");
    if (!torque && !voltage && !out.closed_loop) {
      throw invalid_params("torque", "one of torque or voltage (an array of 3 numbers, per the robot's drive), velocity "
                                     "([vx, vy, omega]) or waypoints is required");
    }
    if (!out.closed_loop) {
      out.input = torque ? sim::Drive::torque : sim::Drive::voltage;
      out.value = (torque ? *torque : *voltage).numbers<3>();
    }
    if (auto at = fields.find("at")) out.at_s = at->at_least(0);
    fields.finish();
    return out;
  });
}

SimStepParams parse_sim_step(const json& params, const RequestLimits& limits) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    fields.alias("duration", "dt", "sim.step advances by dt seconds (duration is sim.run's)");
    SimStepParams out;
    out.sim = fields.required("sim").nonempty_string();
    out.dt_s = fields.required("dt").positive();
    fields.finish();
    check_step(out.dt_s, "dt", limits);
    return out;
  });
}

SimRunParams parse_sim_run(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    fields.alias("dt", "duration", "sim.run runs for a duration or until a time (dt is sim.step's)");
    SimRunParams out;
    out.sim = fields.required("sim").nonempty_string();
    if (auto duration = fields.find("duration")) out.duration_s = duration->positive();
    if (auto until = fields.find("until")) out.until_s = until->positive();
    if (out.duration_s && out.until_s) throw invalid_params("until", "give duration or until, not both");
    if (auto rate = fields.find("rate")) out.rate = rate->at_least(0);
    fields.finish();
    return out;
  });
}

SimStateParams parse_sim_state(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimStateParams out;
    out.sim = fields.required("sim").nonempty_string();
    if (auto robot = fields.find("robot")) out.robot = robot->nonempty_string();
    fields.finish();
    return out;
  });
}

SimTrajectoryParams parse_sim_trajectory(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimTrajectoryParams out;
    out.sim = fields.required("sim").nonempty_string();
    if (auto robot = fields.find("robot")) out.robot = robot->nonempty_string();
    if (auto since = fields.find("since")) out.since_s = since->at_least(0);
    if (auto stride = fields.find("stride")) out.stride = static_cast<std::size_t>(stride->integer_at_least(1));
    fields.finish();
    return out;
  });
}

SimRenderParams parse_sim_render(const json& params, const RequestLimits& limits) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimRenderParams out;
    out.sim = fields.required("sim").nonempty_string();
    out.size = image_size(fields, limits);
    if (auto robots = fields.find("robots")) {
      std::vector<std::string> ids;
      for (const JsonValue& id : robots->elements("robot ids")) ids.push_back(id.nonempty_string());
      out.robots = std::move(ids);
    }
    if (auto window = fields.find("window")) {
      const std::array<double, 4> w = window->numbers<4>();
      if (!(w[2] > w[0])) {
        throw invalid_params("window[2]", "x1 must be greater than x0 (window is [x0, y0, x1, y1], got x0 = " +
                                              sim::format_number(w[0]) + ", x1 = " + sim::format_number(w[2]) + ")");
      }
      if (!(w[3] > w[1])) {
        throw invalid_params("window[3]", "y1 must be greater than y0 (window is [x0, y0, x1, y1], got y0 = " +
                                              sim::format_number(w[1]) + ", y1 = " + sim::format_number(w[3]) + ")");
      }
      out.window_m = w;
    }
    out.title = picture_title(fields);
    fields.finish();
    return out;
  });
}

SimSubscribeParams parse_sim_subscribe(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimSubscribeParams out;
    out.sim = fields.required("sim").nonempty_string();
    out.every_s = fields.required("every").positive();
    fields.finish();
    return out;
  });
}

SimUnsubscribeParams parse_sim_unsubscribe(const json& params) {
  return reading("params", [&] {
    JsonReader fields = params_reader(params);
    SimUnsubscribeParams out{fields.required("subscription").nonempty_string()};
    fields.finish();
    return out;
  });
}

ScenarioRunParams parse_scenario_run(const json& params, const RequestLimits& limits) {
  return reading("scenario", [&] {
    JsonReader fields = params_reader(params);
    ScenarioRunParams out;
    const JsonValue scenario = fields.required("scenario");
    JsonReader scenario_fields(scenario);
    if (auto robots = scenario_fields.find("robots")) check_robot_count(*robots, limits);
    try {
      out.scenario = sim::parse_scenario(scenario.json());
    } catch (const sim::InputError& e) {
      throw e.within("scenario");
    }
    check_step(out.scenario.duration_s, "scenario.duration", limits);
    if (auto render = fields.find("render")) {
      JsonReader size(*render);
      out.render = image_size(size, limits);
      out.render_title = picture_title(size);
      size.finish();
    }
    out.trajectory = fields.optional<bool>("trajectory", true);
    out.keep = fields.optional<bool>("keep", false);
    fields.finish();
    return out;
  });
}

}  // namespace twomr::protocol
