#pragma once
// Results and notification params of docs/protocol.md "Methods", built from twomr_sim's types with the
// to_json functions of shapes.hpp, so the server never spells a result shape itself.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/protocol/errors.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::protocol {

struct LimitsInfo {
  std::size_t max_message_bytes = 0;
  std::size_t max_simulations = 0;
  std::size_t max_robots = 0;
  double max_step_s = 0;
  int max_image_px = 0;
  std::size_t max_connections = 0;
  std::size_t max_samples = 0;  // extension: robot-samples one simulation may record
  std::size_t memory_budget_mb = 0;  // extension: what all simulations together may hold (MiB)
};

struct ServerInfo {
  std::string name = "twomr-server";
  std::string version;
  int protocol = 1;
  double uptime_s = 0;
  std::size_t simulations = 0;
  std::size_t robots = 0;
  std::size_t threads = 0;
  LimitsInfo limits;
  std::vector<std::string> methods;  // extension: the methods this server answers
};

struct SimulationSummary {
  std::string sim;
  std::string name;
  double t_s = 0;
  std::vector<std::string> robots;
  bool running = false;
  bool stepping = false;  // extension: a sim.step is part way
};

nlohmann::json server_info_result(const ServerInfo& info);
nlohmann::json presets_result();  // {presets: {name: {param: value}}}
nlohmann::json sim_created_result(const std::string& sim, double t_s, const std::vector<std::string>& robots);
nlohmann::json sim_list_result(const std::vector<SimulationSummary>& simulations);
nlohmann::json empty_result();                                   // {}
nlohmann::json time_result(double t_s);                          // {t}
nlohmann::json running_result(double t_s, bool running);         // {t, running}
nlohmann::json states_result(double t_s, const std::vector<sim::RobotState>& states);  // {t, robots}
// dump(states_result(t_s, states)) byte for byte, written directly: sim.state and sim.step answer
// with it many thousand times a second, and the json tree was most of their cost.
std::string states_result_text(double t_s, const std::vector<sim::RobotState>& states);
nlohmann::json trajectories_result(const std::vector<sim::Trajectory>& trajectories);   // {robots}
// sim.trajectory's result: {robots, events, from_t, events_from}, from_t (s) the time of the
// oldest sample the simulation still holds, events_from (s) the time from which it holds events
// (extensions: older ones were dropped from its window, or precede the checkpoint it was restored from).
nlohmann::json trajectories_result(const std::vector<sim::Trajectory>& trajectories,
                                   const std::vector<sim::SimEvent>& events, double from_t_s, double events_from_s);
// A sim.step that a sim.pause or sim.destroy interrupted: {interrupted: true, robots, t}, t the
// time it reached (extension).
nlohmann::json interrupted_step_result(double t_s, const std::vector<sim::RobotState>& states);
nlohmann::json subscription_result(const std::string& subscription);                   // {subscription}
nlohmann::json png_result(int width_px, int height_px, const std::string& png_bytes);   // base64 inside

// scenario.run: {sim?, name, t, robots, trajectories?, png?}, to_json(ScenarioResult)'s shape
// (shapes.hpp) with the kept simulation and the picture; png_bytes is raw PNG (encoded here).
nlohmann::json scenario_result(const std::optional<std::string>& sim, const std::string& name, double t_s,
                               const std::vector<sim::RobotState>& states,
                               const std::vector<sim::Trajectory>* trajectories,
                               const std::string* png_bytes);
// The same with the run's events ({..., events}).
nlohmann::json scenario_result(const std::optional<std::string>& sim, const std::string& name, double t_s,
                               const std::vector<sim::RobotState>& states,
                               const std::vector<sim::Trajectory>* trajectories, const std::string* png_bytes,
                               const std::vector<sim::SimEvent>& events);
// A sim.event notification's params: {sim, subscription, t, robot, event, index?, with?}.
nlohmann::json event_notification(const std::string& sim, const std::string& subscription, const sim::SimEvent& event);

// Notification params.
nlohmann::json state_notification(const std::string& sim, const std::string& subscription, double t_s,
                                  const std::vector<sim::RobotState>& states);
// dump(state_notification(...)) byte for byte, as states_result_text.
std::string state_notification_text(const std::string& sim, const std::string& subscription, double t_s,
                                    const std::vector<sim::RobotState>& states);
enum class FinishReason { done, paused, destroyed, error };
const char* to_string(FinishReason reason);
nlohmann::json finished_notification(const std::string& sim, double t_s, FinishReason reason,
                                     const RpcError* error = nullptr);

std::string base64_encode(const std::string& bytes);

// ---- Durability (docs/protocol.md "Durability") ----
// A states_result_text with "state_hash" added: sim.state's answer.
std::string with_state_hash(std::string result_text, const std::string& state_hash);
nlohmann::json snapshot_result(nlohmann::json snapshot);                   // {snapshot}
nlohmann::json fork_result(const std::string& sim, double t_s);            // {sim, t}

}  // namespace twomr::protocol
