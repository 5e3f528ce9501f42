#include "twomr/protocol/results.hpp"

#include <string_view>
#include <type_traits>

#include "json_text.hpp"
#include "twomr/protocol/shapes.hpp"

namespace twomr::protocol {

using nlohmann::json;

json to_json(const sim::RobotState& state) {
  json out = json::object();
  for_each_member(state, [&out](const char* key, const auto& value) {
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, sim::EnergyState>) {
      json& energy = out[key] = json::object();
      for_each_member(value, [&energy](const char* name, double joules) { energy[name] = joules; });
    } else {
      out[key] = value;
    }
  });
  return out;
}

json to_json(const sim::Trajectory& trajectory) {
  return json{{"id", trajectory.id},
              {"t", trajectory.t_s},
              {"x", trajectory.x_m},
              {"y", trajectory.y_m},
              {"theta", trajectory.theta_rad},
              {"vx", trajectory.vx_m_s},
              {"vy", trajectory.vy_m_s},
              {"omega", trajectory.omega_rad_s},
              {"wheel_speed", trajectory.wheel_speed_rad_s},
              {"odometry_x", trajectory.odometry_x_m},
              {"odometry_y", trajectory.odometry_y_m},
              {"odometry_theta", trajectory.odometry_theta_rad}};
}

namespace {

json state_array(const std::vector<sim::RobotState>& states) {
  json robots = json::array();
  for (const auto& state : states) robots.push_back(to_json(state));
  return robots;
}

json trajectory_array(const std::vector<sim::Trajectory>& trajectories) {
  json robots = json::array();
  for (const auto& trajectory : trajectories) robots.push_back(to_json(trajectory));
  return robots;
}

// scenario.run and twomr-sim answer with this one shape.
json scenario_shape(const std::string& name, double t_s, const std::vector<sim::RobotState>& states,
                    const std::vector<sim::Trajectory>* trajectories, const std::vector<sim::SimEvent>* events) {
  json out{{"name", name}, {"t", t_s}, {"robots", state_array(states)}};
  if (trajectories) out["trajectories"] = trajectory_array(*trajectories);
  if (events) out["events"] = to_json(*events);
  return out;
}

}  // namespace

json to_json(const sim::ScenarioResult& result, bool with_trajectories) {
  return scenario_shape(result.name, result.t_s, result.final_states,
                        with_trajectories ? &result.trajectories : nullptr, &result.events);
}

json to_json(const sim::SimEvent& event) {
  json out{{"t", event.t_s}, {"robot", event.robot}, {"event", event.event}};
  if (event.index) out["index"] = *event.index;
  if (event.with) out["with"] = *event.with;
  return out;
}

json to_json(const std::vector<sim::SimEvent>& events) {
  json out = json::array();
  for (const auto& event : events) out.push_back(to_json(event));
  return out;
}

json to_json(const sim::RobotParams& params) {
  json out = json::object();
  for (const std::string& name : sim::RobotParams::names()) out[name] = params.get(name);
  return out;
}

json server_info_result(const ServerInfo& info) {
  return json{
      {"name", info.name},
      {"version", info.version},
      {"protocol", info.protocol},
      {"uptime_s", info.uptime_s},
      {"simulations", info.simulations},
      {"robots", info.robots},
      {"threads", info.threads},
      {"limits",
       {{"max_message_bytes", info.limits.max_message_bytes},
        {"max_simulations", info.limits.max_simulations},
        {"max_robots", info.limits.max_robots},
        {"max_step_s", info.limits.max_step_s},
        {"max_image_px", info.limits.max_image_px},
        {"max_connections", info.limits.max_connections},
        {"max_samples", info.limits.max_samples},
        {"memory_budget_mb", info.limits.memory_budget_mb}}},
      {"methods", info.methods},
  };
}

json presets_result() {
  json presets = json::object();
  for (const auto& [name, params] : sim::presets()) presets[name] = to_json(params);
  return json{{"presets", std::move(presets)}};
}

json sim_created_result(const std::string& sim, double t_s, const std::vector<std::string>& robots) {
  return json{{"sim", sim}, {"t", t_s}, {"robots", robots}};
}

json sim_list_result(const std::vector<SimulationSummary>& simulations) {
  json list = json::array();
  for (const auto& s : simulations) {
    // state (extension): what it is doing, "running" a sim.run, "stepping" a sim.step part way.
    const char* state = s.running ? "running" : s.stepping ? "stepping" : "idle";
    list.push_back(json{{"sim", s.sim}, {"name", s.name}, {"t", s.t_s}, {"robots", s.robots}, {"running", s.running},
                        {"state", state}});
  }
  return json{{"simulations", std::move(list)}};
}

json empty_result() { return json::object(); }

json time_result(double t_s) { return json{{"t", t_s}}; }

json running_result(double t_s, bool running) { return json{{"t", t_s}, {"running", running}}; }

json states_result(double t_s, const std::vector<sim::RobotState>& states) {
  return json{{"t", t_s}, {"robots", state_array(states)}};
}

namespace {

// A state's text is about 600 bytes, at most ~1000 with every one of its 31 numbers at 24
// characters: this much per state makes the whole answer one allocation in nearly every case.
constexpr std::size_t kStateTextBytes = 896;

void put_value(text::Writer& out, double value) { out.number(value); }
void put_value(text::Writer& out, const std::string& value) { out.string(value); }
void put_value(text::Writer& out, bool value) { out.put(value ? "true" : "false"); }
void put_value(text::Writer& out, const std::array<double, 3>& value) {
  out.put('[');
  out.number(value[0]);
  out.put(',');
  out.number(value[1]);
  out.put(',');
  out.number(value[2]);
  out.put(']');
}

// An object in for_each_member's order, which is the sorted order dump() uses; the keys
// are plain ASCII identifiers, so they need no escaping.
template <class Value>
void put_object(text::Writer& out, const Value& value) {
  char separator = '{';
  for_each_member(value, [&out, &separator](std::string_view key, const auto& member) {
    out.put(separator);
    separator = ',';
    out.put('"');
    out.put(key);
    out.put("\":");
    if constexpr (std::is_same_v<std::decay_t<decltype(member)>, sim::EnergyState>) {
      put_object(out, member);
    } else {
      put_value(out, member);
    }
  });
  if (separator == '{') out.put('{');
  out.put('}');
}

void put_state_array(text::Writer& out, const std::vector<sim::RobotState>& states) {
  out.put('[');
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (i) out.put(',');
    put_object(out, states[i]);
  }
  out.put(']');
}

}  // namespace

std::string states_result_text(double t_s, const std::vector<sim::RobotState>& states) {
  std::string result;
  result.reserve(32 + states.size() * kStateTextBytes);
  text::Writer out(result);
  out.put("{\"robots\":");
  put_state_array(out, states);
  out.put(",\"t\":");
  out.number(t_s);
  out.put('}');
  out.flush();
  return result;
}

json trajectories_result(const std::vector<sim::Trajectory>& trajectories) {
  return json{{"robots", trajectory_array(trajectories)}};
}

json trajectories_result(const std::vector<sim::Trajectory>& trajectories, const std::vector<sim::SimEvent>& events,
                         double from_t_s, double events_from_s) {
  return json{{"robots", trajectory_array(trajectories)},
              {"events", to_json(events)},
              {"from_t", from_t_s},
              {"events_from", events_from_s}};
}

json interrupted_step_result(double t_s, const std::vector<sim::RobotState>& states) {
  json out = states_result(t_s, states);
  out["interrupted"] = true;
  return out;
}

json subscription_result(const std::string& subscription) { return json{{"subscription", subscription}}; }

json png_result(int width_px, int height_px, const std::string& png_bytes) {
  return json{{"format", "png"}, {"width", width_px}, {"height", height_px}, {"png", base64_encode(png_bytes)}};
}

json scenario_result(const std::optional<std::string>& sim, const std::string& name, double t_s,
                     const std::vector<sim::RobotState>& states, const std::vector<sim::Trajectory>* trajectories,
                     const std::string* png_bytes) {
  json out = scenario_shape(name, t_s, states, trajectories, nullptr);
  if (sim) out["sim"] = *sim;
  if (png_bytes) out["png"] = base64_encode(*png_bytes);
  return out;
}

json scenario_result(const std::optional<std::string>& sim, const std::string& name, double t_s,
                     const std::vector<sim::RobotState>& states, const std::vector<sim::Trajectory>* trajectories,
                     const std::string* png_bytes, const std::vector<sim::SimEvent>& events) {
  json out = scenario_result(sim, name, t_s, states, trajectories, png_bytes);
  out["events"] = to_json(events);
  return out;
}

json event_notification(const std::string& sim, const std::string& subscription, const sim::SimEvent& event) {
  json out = to_json(event);
  out["sim"] = sim;
  out["subscription"] = subscription;
  return out;
}

json state_notification(const std::string& sim, const std::string& subscription, double t_s,
                        const std::vector<sim::RobotState>& states) {
  return json{{"sim", sim}, {"subscription", subscription}, {"t", t_s}, {"robots", state_array(states)}};
}

std::string state_notification_text(const std::string& sim, const std::string& subscription, double t_s,
                                    const std::vector<sim::RobotState>& states) {
  std::string result;
  result.reserve(64 + sim.size() + subscription.size() + states.size() * kStateTextBytes);
  text::Writer out(result);
  out.put("{\"robots\":");
  put_state_array(out, states);
  out.put(",\"sim\":");
  out.string(sim);
  out.put(",\"subscription\":");
  out.string(subscription);
  out.put(",\"t\":");
  out.number(t_s);
  out.put('}');
  out.flush();
  return result;
}

const char* to_string(FinishReason reason) {
  switch (reason) {
    case FinishReason::done: return "done";
    case FinishReason::paused: return "paused";
    case FinishReason::destroyed: return "destroyed";
    case FinishReason::error: return "error";
  }
  return "error";
}

json finished_notification(const std::string& sim, double t_s, FinishReason reason, const RpcError* error) {
  json out{{"sim", sim}, {"t", t_s}, {"reason", to_string(reason)}};
  if (error) {
    json e{{"code", static_cast<int>(error->code())}, {"message", error->what()}};
    if (!error->data().is_null()) e["data"] = error->data();
    out["error"] = std::move(e);
  }
  return out;
}

std::string base64_encode(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned n = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += kAlphabet[n & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned n = static_cast<unsigned char>(bytes[i]) << 16;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned n = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string with_state_hash(std::string result_text, const std::string& state_hash) {
  // {"robots":[...],"t":T}: the hash goes in before "t", the last member, so the members stay in
  // the sorted order a json dump gives (hex digits need no escaping).
  const auto t = result_text.rfind(",\"t\":");
  if (t == std::string::npos) return result_text;
  return result_text.substr(0, t) + ",\"state_hash\":\"" + state_hash + "\"" + result_text.substr(t);
}

json snapshot_result(json snapshot) { return json{{"snapshot", std::move(snapshot)}}; }

json fork_result(const std::string& sim, double t_s) { return json{{"sim", sim}, {"t", t_s}}; }

}  // namespace twomr::protocol
