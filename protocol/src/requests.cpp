#include "twomr/protocol/requests.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <utility>

#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/scenario/json.hpp"

namespace twomr::protocol {
namespace {

using nlohmann::json;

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

std::string format_number(double x) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", x);
  return text;
}

std::string join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::string index_field(const std::string& field, std::size_t i) { return field + "[" + std::to_string(i) + "]"; }

std::string type_name(const json& value) {
  if (is_number_overflow(value)) return "a number beyond double range";
  return std::string("a value of type ") + value.type_name();
}

double number_value(const json& value, const std::string& field) {
  if (!value.is_number()) throw invalid_params(field, "must be a number, got " + type_name(value));
  const double x = value.get<double>();
  if (!std::isfinite(x)) throw invalid_params(field, "must be finite");
  return x;
}

// A time, duration, dt, every or sample_dt: finite and > 0.
double positive_time(const json& value, const std::string& field) {
  const double x = number_value(value, field);
  if (!(x > 0)) throw invalid_params(field, "must be > 0");
  return x;
}

double non_negative(const json& value, const std::string& field) {
  const double x = number_value(value, field);
  if (!(x >= 0)) throw invalid_params(field, "must be >= 0");
  return x;
}

std::string string_value(const json& value, const std::string& field, bool allow_empty = false) {
  if (!value.is_string()) throw invalid_params(field, "must be a string, got " + type_name(value));
  const auto& text = value.get_ref<const std::string&>();
  if (!allow_empty && text.empty()) throw invalid_params(field, "must not be empty");
  return text;
}

bool bool_value(const json& value, const std::string& field) {
  if (!value.is_boolean()) throw invalid_params(field, "must be true or false, got " + type_name(value));
  return value.get<bool>();
}

// Integers may be written 800 or 800.0; anything with a fraction or beyond range is rejected.
long long integer_value(const json& value, const std::string& field) {
  if (value.is_number_integer()) return value.get<long long>();
  if (value.is_number_unsigned()) {
    const auto u = value.get<unsigned long long>();
    if (u > static_cast<unsigned long long>(std::numeric_limits<long long>::max())) {
      throw invalid_params(field, "is too large");
    }
    return static_cast<long long>(u);
  }
  if (value.is_number_float()) {
    const double x = number_value(value, field);
    if (std::floor(x) != x || std::fabs(x) > 9.0e15) throw invalid_params(field, "must be an integer");
    return static_cast<long long>(x);
  }
  throw invalid_params(field, "must be an integer, got " + type_name(value));
}

sim::Vec3 vec3_value(const json& value, const std::string& field) {
  if (!value.is_array() || value.size() != 3) throw invalid_params(field, "must be an array of 3 numbers");
  sim::Vec3 out{};
  for (std::size_t i = 0; i < 3; ++i) out[i] = number_value(value[i], index_field(field, i));
  return out;
}

// Reads the members of one params object by name; finish() rejects the ones nobody asked for.
class Fields {
 public:
  Fields(const json& object, std::string prefix) : object_(object), prefix_(std::move(prefix)) {
    if (!object_.is_object()) {
      throw invalid_params(prefix_.empty() ? "params" : prefix_,
                           "must be an object (params are passed by name), got " + type_name(object_));
    }
  }

  const json* find(const std::string& key) {
    seen_.insert(key);
    auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }
  const json& required(const std::string& key) {
    const json* value = find(key);
    if (!value) throw invalid_params(field(key), "is required");
    return *value;
  }
  std::string field(const std::string& key) const { return join(prefix_, key); }

  std::string required_string(const std::string& key) { return string_value(required(key), field(key)); }
  std::optional<std::string> optional_string(const std::string& key) {
    const json* value = find(key);
    if (!value) return std::nullopt;
    return string_value(*value, field(key));
  }
  double required_positive_time(const std::string& key) { return positive_time(required(key), field(key)); }
  std::optional<double> optional_positive_time(const std::string& key) {
    const json* value = find(key);
    if (!value) return std::nullopt;
    return positive_time(*value, field(key));
  }
  bool optional_bool(const std::string& key, bool fallback) {
    const json* value = find(key);
    return value ? bool_value(*value, field(key)) : fallback;
  }

  void finish() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (!seen_.count(it.key())) throw invalid_params(field(it.key()), "unknown field");
    }
  }

 private:
  const json& object_;
  std::string prefix_;
  std::set<std::string> seen_;
};

ImageSize image_size(Fields& fields, const RequestLimits& limits, bool required) {
  ImageSize size;
  for (auto [key, target] : {std::pair{"width", &size.width_px}, std::pair{"height", &size.height_px}}) {
    const json* value = required ? &fields.required(key) : fields.find(key);
    if (!value) continue;
    const long long px = integer_value(*value, fields.field(key));
    if (px < 16) throw invalid_params(fields.field(key), "must be at least 16 px");
    if (px > limits.max_image_px) {
      throw limit_exceeded("max_image_px", fields.field(key) + " " + std::to_string(px) + " px is over the limit of " +
                                               std::to_string(limits.max_image_px) + " px");
    }
    *target = static_cast<int>(px);
  }
  return size;
}

void check_robot_count(const json& robots, const std::string& field, const RequestLimits& limits) {
  if (!robots.is_array()) throw invalid_params(field, "must be an array of robot specs, got " + type_name(robots));
  if (robots.empty()) throw invalid_params(field, "at least one robot is required");
  if (robots.size() > limits.max_robots) {
    throw limit_exceeded("max_robots", std::to_string(robots.size()) + " robots is over the limit of " +
                                           std::to_string(limits.max_robots) + " per simulation");
  }
}

// Runs one of twomr_sim's JSON parsers, translating its InputError (and any nlohmann type error)
// into -32602 naming the field; `prefix` is prepended to the sim's field paths.
template <class F>
auto with_sim_errors(const std::string& prefix, const std::string& fallback_field, F&& parse) {
  try {
    return parse();
  } catch (const sim::InputError& e) {
    const std::string field = e.field().empty() ? fallback_field : join(prefix, e.field());
    throw RpcError(ErrorCode::invalid_params, e.what(), field);
  } catch (const nlohmann::json::exception& e) {
    throw RpcError(ErrorCode::invalid_params, e.what(), fallback_field);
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
  Fields(params, "").finish();
}

AuthParams parse_auth(const json& params) {
  Fields fields(params, "");
  AuthParams out;
  out.token = string_value(fields.required("token"), "token", /*allow_empty=*/true);
  fields.finish();
  return out;
}

ModelDescribeParams parse_model_describe(const json& params) {
  Fields fields(params, "");
  ModelDescribeParams out;
  if (auto preset = fields.optional_string("preset")) out.preset = *preset;
  if (auto drive = fields.optional_string("drive")) {
    out.drive = with_sim_errors("", "drive", [&] { return sim::parse_drive(*drive); });
  }
  out.resolved = with_sim_errors("", "preset", [&] { return sim::preset(out.preset); });
  if (const json* overrides = fields.find("params")) {
    Fields names(*overrides, "params");
    for (auto it = overrides->begin(); it != overrides->end(); ++it) {
      const std::string field = "params." + it.key();
      const double value = number_value(it.value(), field);
      with_sim_errors("params", field, [&] {
        out.resolved.set(it.key(), value);
        return 0;
      });
      out.params[it.key()] = value;
    }
    with_sim_errors("params", "params", [&] {
      out.resolved.validate();
      return 0;
    });
  }
  fields.finish();
  return out;
}

SimCreateParams parse_sim_create(const json& params, const RequestLimits& limits) {
  Fields fields(params, "");
  check_robot_count(fields.required("robots"), "robots", limits);
  SimCreateParams out;
  out.config = with_sim_errors("", "robots", [&] { return sim::parse_simulation_config(params, ""); });
  if (out.config.robots.size() > limits.max_robots) throw limit_exceeded("max_robots", "too many robots");
  return out;
}

SimRefParams parse_sim_ref(const json& params) {
  Fields fields(params, "");
  SimRefParams out{fields.required_string("sim")};
  fields.finish();
  return out;
}

SimCommandParams parse_sim_command(const json& params) {
  Fields fields(params, "");
  SimCommandParams out;
  out.sim = fields.required_string("sim");
  out.robot = fields.required_string("robot");
  const json* torque = fields.find("torque");
  const json* voltage = fields.find("voltage");
  if (torque && voltage) throw invalid_params("voltage", "give torque or voltage, not both");
  if (!torque && !voltage) throw invalid_params("torque", "one of torque or voltage is required");
  out.input = torque ? sim::Drive::torque : sim::Drive::voltage;
  out.value = vec3_value(torque ? *torque : *voltage, torque ? "torque" : "voltage");
  if (const json* at = fields.find("at")) out.at_s = non_negative(*at, "at");
  fields.finish();
  return out;
}

SimStepParams parse_sim_step(const json& params, const RequestLimits& limits) {
  Fields fields(params, "");
  SimStepParams out;
  out.sim = fields.required_string("sim");
  out.dt_s = fields.required_positive_time("dt");
  fields.finish();
  if (out.dt_s > limits.max_step_s) {
    throw limit_exceeded("max_step_s", "dt " + format_number(out.dt_s) + " s is over the limit of " +
                                           format_number(limits.max_step_s) + " s per request");
  }
  return out;
}

SimRunParams parse_sim_run(const json& params) {
  Fields fields(params, "");
  SimRunParams out;
  out.sim = fields.required_string("sim");
  out.duration_s = fields.optional_positive_time("duration");
  out.until_s = fields.optional_positive_time("until");
  if (out.duration_s && out.until_s) throw invalid_params("until", "give duration or until, not both");
  if (const json* rate = fields.find("rate")) out.rate = non_negative(*rate, "rate");
  fields.finish();
  return out;
}

SimStateParams parse_sim_state(const json& params) {
  Fields fields(params, "");
  SimStateParams out;
  out.sim = fields.required_string("sim");
  out.robot = fields.optional_string("robot");
  fields.finish();
  return out;
}

SimTrajectoryParams parse_sim_trajectory(const json& params) {
  Fields fields(params, "");
  SimTrajectoryParams out;
  out.sim = fields.required_string("sim");
  out.robot = fields.optional_string("robot");
  if (const json* since = fields.find("since")) out.since_s = non_negative(*since, "since");
  if (const json* stride = fields.find("stride")) {
    const long long n = integer_value(*stride, "stride");
    if (n < 1) throw invalid_params("stride", "must be an integer >= 1");
    out.stride = static_cast<std::size_t>(n);
  }
  fields.finish();
  return out;
}

SimRenderParams parse_sim_render(const json& params, const RequestLimits& limits) {
  Fields fields(params, "");
  SimRenderParams out;
  out.sim = fields.required_string("sim");
  out.size = image_size(fields, limits, /*required=*/false);
  if (const json* robots = fields.find("robots")) {
    if (!robots->is_array()) throw invalid_params("robots", "must be an array of robot ids");
    std::vector<std::string> ids;
    for (std::size_t i = 0; i < robots->size(); ++i) ids.push_back(string_value((*robots)[i], index_field("robots", i)));
    out.robots = std::move(ids);
  }
  if (const json* window = fields.find("window")) {
    if (!window->is_array() || window->size() != 4) {
      throw invalid_params("window", "must be an array [x0, y0, x1, y1] of 4 numbers");
    }
    std::array<double, 4> w{};
    for (std::size_t i = 0; i < 4; ++i) w[i] = number_value((*window)[i], index_field("window", i));
    if (!(w[2] > w[0])) throw invalid_params("window[2]", "x1 must be greater than x0");
    if (!(w[3] > w[1])) throw invalid_params("window[3]", "y1 must be greater than y0");
    out.window_m = w;
  }
  fields.finish();
  return out;
}

SimSubscribeParams parse_sim_subscribe(const json& params) {
  Fields fields(params, "");
  SimSubscribeParams out;
  out.sim = fields.required_string("sim");
  out.every_s = fields.required_positive_time("every");
  fields.finish();
  return out;
}

SimUnsubscribeParams parse_sim_unsubscribe(const json& params) {
  Fields fields(params, "");
  SimUnsubscribeParams out{fields.required_string("subscription")};
  fields.finish();
  return out;
}

ScenarioRunParams parse_scenario_run(const json& params, const RequestLimits& limits) {
  Fields fields(params, "");
  ScenarioRunParams out;
  const json& scenario = fields.required("scenario");
  if (!scenario.is_object()) throw invalid_params("scenario", "must be an object, got " + type_name(scenario));
  if (auto robots = scenario.find("robots"); robots != scenario.end()) {
    check_robot_count(*robots, "scenario.robots", limits);
  }
  out.scenario = with_sim_errors("scenario", "scenario", [&] { return sim::parse_scenario(scenario); });
  if (out.scenario.config.robots.size() > limits.max_robots) throw limit_exceeded("max_robots", "too many robots");
  if (!(out.scenario.duration_s > 0) || !std::isfinite(out.scenario.duration_s)) {
    throw invalid_params("scenario.duration", "must be finite and > 0");
  }
  if (out.scenario.duration_s > limits.max_step_s) {
    throw limit_exceeded("max_step_s", "scenario.duration " + format_number(out.scenario.duration_s) +
                                           " s is over the limit of " + format_number(limits.max_step_s) +
                                           " s per request");
  }
  if (const json* render = fields.find("render")) {
    Fields size(*render, "render");
    out.render = image_size(size, limits, /*required=*/false);
    size.finish();
  }
  out.trajectory = fields.optional_bool("trajectory", true);
  out.keep = fields.optional_bool("keep", false);
  fields.finish();
  return out;
}

}  // namespace twomr::protocol
