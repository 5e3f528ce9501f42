#pragma once
// Typed params of every method of docs/protocol.md "Methods", and their validation. Each parse_* function takes
// the request's params (an object) and either returns the typed request or throws RpcError:
// -32602 with data naming the field ("dt", "torque[2]", "robots[1].params.m", "render.width"),
// or -32006 with data naming the limit ("max_robots", "max_step_s", "max_image_px").
// Unknown fields are rejected too (-32602 naming them, with the nearest known field), so that a
// misspelt "until" cannot turn a bounded run into an endless one. Every field is read by core's
// JsonReader; robot specs and scenarios by twomr_sim's json.hpp, which checks their values once.
#include <array>
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/protocol/errors.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::protocol {

enum class Method {
  auth,
  server_info,
  model_presets,
  model_describe,
  sim_create,
  sim_list,
  sim_destroy,
  sim_command,
  sim_step,
  sim_run,
  sim_pause,
  sim_state,
  sim_trajectory,
  sim_render,
  sim_subscribe,
  sim_unsubscribe,
  scenario_run,
};

std::optional<Method> find_method(std::string_view name);
std::string_view method_name(Method method);
const std::vector<Method>& all_methods();

// Limits the params are checked against (the server's flags); exceeding one is -32006.
struct RequestLimits {
  std::size_t max_robots = 64;       // robots per simulation or scenario
  double max_step_s = 3600.0;        // sim time one sim.step or scenario.run may advance (s)
  int max_image_px = 4096;           // largest width or height of an image (px)
};

struct ImageSize {
  int width_px = 800;
  int height_px = 800;
  // Which of them the request gave: with only one, the picture's other side follows the scene's
  // aspect (docs/rendering.md, "Canvas size").
  bool width_given = false;
  bool height_given = false;
};

struct AuthParams {
  std::string token;
};

struct ModelDescribeParams {
  std::string preset = "paper";
  sim::Drive drive = sim::Drive::torque;
  std::map<std::string, double> params;  // overrides of the preset (docs/protocol.md "model.describe")
  sim::RobotParams resolved;             // preset + overrides, validated
};

struct SimCreateParams {
  sim::SimulationConfig config;
};

// sim.destroy and sim.pause.
struct SimRefParams {
  std::string sim;
};

struct SimCommandParams {
  std::string sim;
  std::string robot;
  sim::Drive input = sim::Drive::torque;  // which key was given: "torque" or "voltage"
  sim::Vec3 value{};
  std::optional<double> at_s;  // nullopt: now (while running: the next sample boundary)
  // A velocity or waypoints command (then input and value are unused).
  std::optional<sim::Command> closed_loop;
};

struct SimStepParams {
  std::string sim;
  double dt_s = 0;
};

struct SimRunParams {
  std::string sim;
  std::optional<double> duration_s;
  std::optional<double> until_s;
  double rate = 0;  // sim seconds per wall second; 0 = as fast as possible
};

struct SimStateParams {
  std::string sim;
  std::optional<std::string> robot;
};

struct SimTrajectoryParams {
  std::string sim;
  std::optional<std::string> robot;
  double since_s = 0;
  std::size_t stride = 1;
};

struct SimRenderParams {
  std::string sim;
  ImageSize size;
  std::optional<std::vector<std::string>> robots;
  std::optional<std::array<double, 4>> window_m;  // [x0, y0, x1, y1], x1 > x0, y1 > y0
  std::optional<std::string> title;               // the caption; absent: the simulation's name
};

struct SimSubscribeParams {
  std::string sim;
  double every_s = 0;
};

struct SimUnsubscribeParams {
  std::string subscription;
};

struct ScenarioRunParams {
  sim::Scenario scenario;
  std::optional<ImageSize> render;
  std::optional<std::string> render_title;  // render.title; absent: the scenario's name
  bool trajectory = true;
  bool keep = false;
};

// Methods without params accept a missing params or an empty object.
void parse_no_params(const nlohmann::json& params);
AuthParams parse_auth(const nlohmann::json& params);
ModelDescribeParams parse_model_describe(const nlohmann::json& params);
SimCreateParams parse_sim_create(const nlohmann::json& params, const RequestLimits& limits);
SimRefParams parse_sim_ref(const nlohmann::json& params);
SimCommandParams parse_sim_command(const nlohmann::json& params);
SimStepParams parse_sim_step(const nlohmann::json& params, const RequestLimits& limits);
SimRunParams parse_sim_run(const nlohmann::json& params);
SimStateParams parse_sim_state(const nlohmann::json& params);
SimTrajectoryParams parse_sim_trajectory(const nlohmann::json& params);
SimRenderParams parse_sim_render(const nlohmann::json& params, const RequestLimits& limits);
SimSubscribeParams parse_sim_subscribe(const nlohmann::json& params);
SimUnsubscribeParams parse_sim_unsubscribe(const nlohmann::json& params);
ScenarioRunParams parse_scenario_run(const nlohmann::json& params, const RequestLimits& limits);

}  // namespace twomr::protocol
