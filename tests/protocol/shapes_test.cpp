// The JSON shapes of docs/protocol.md "Data shapes" (shapes.hpp): members, key order, numbers, and
// one scenario result shape for scenario.run and twomr-sim.
#include "twomr/protocol/shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "twomr/protocol/results.hpp"
#include "twomr/scenario/json.hpp"

namespace twomr::protocol {
namespace {

using nlohmann::json;

std::set<std::string> keys(const json& j) {
  std::set<std::string> result;
  for (const auto& [key, value] : j.items()) result.insert(key);
  return result;
}

TEST(Shapes, RobotStateHasProtocolShape) {
  sim::RobotState state;
  state.id = "r1";
  state.t_s = 0.5;
  state.obs.pose = {1, 2, 3};
  state.obs.velocity = {4, 5, 6};
  state.obs.wheel_speed_rad_s = {7, 8, 9};
  state.obs.current_A = {0.1, 0.2, 0.3};
  state.obs.slip_m_s = {-1, 0, 1};
  state.obs.energy = {10, 20, 12};
  const json j = to_json(state);
  EXPECT_EQ(keys(j), (std::set<std::string>{"id", "t", "pose", "velocity", "wheel_speed", "current", "slip", "energy",
                                            "odometry", "target", "saturated", "control"}));
  EXPECT_EQ(j["control"], "open-loop");
  EXPECT_EQ(j["saturated"], false);
  EXPECT_EQ(j["id"], "r1");
  EXPECT_EQ(j["t"], 0.5);
  EXPECT_EQ(j["pose"], json::parse("[1, 2, 3]"));
  EXPECT_EQ(j["velocity"], json::parse("[4, 5, 6]"));
  EXPECT_EQ(j["wheel_speed"], json::parse("[7, 8, 9]"));
  EXPECT_EQ(j["current"], json::parse("[0.1, 0.2, 0.3]"));
  EXPECT_EQ(j["slip"], json::parse("[-1, 0, 1]"));
  EXPECT_EQ(j["energy"], json::parse(R"({"stored": 10, "supplied": 20, "dissipated": 12})"));
}

// results.cpp's text writer emits the members in for_each_member's order and relies on it being
// the order in which nlohmann dumps the object to_json builds (ascending keys).
TEST(Shapes, RobotStateMembersAreListedInDumpOrder) {
  const sim::RobotState state;
  std::vector<std::string> listed;
  std::vector<std::string> energy_listed;
  for_each_member(state, [&](const char* key, const auto& value) {
    listed.emplace_back(key);
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, sim::EnergyState>) {
      for_each_member(value, [&](const char* name, double) { energy_listed.emplace_back(name); });
    }
  });
  const json j = to_json(state);
  std::vector<std::string> dumped;
  for (const auto& [key, value] : j.items()) dumped.push_back(key);
  EXPECT_EQ(listed, dumped);
  std::vector<std::string> energy_dumped;
  for (const auto& [key, value] : j.at("energy").items()) energy_dumped.push_back(key);
  EXPECT_EQ(energy_listed, energy_dumped);
  EXPECT_TRUE(std::is_sorted(listed.begin(), listed.end()));
  EXPECT_TRUE(std::is_sorted(energy_listed.begin(), energy_listed.end()));
}

TEST(Shapes, TrajectoryAndScenarioResultHaveProtocolShape) {
  sim::Trajectory tr;
  tr.id = "r1";
  tr.t_s = {0, 0.01};
  tr.x_m = {0, 1};
  tr.y_m = {0, 2};
  tr.theta_rad = {0, 3};
  tr.vx_m_s = {0, 4};
  tr.vy_m_s = {0, 5};
  tr.omega_rad_s = {0, 6};
  tr.wheel_speed_rad_s = {std::vector<double>{0, 7}, {0, 8}, {0, 9}};
  const json j = to_json(tr);
  EXPECT_EQ(keys(j), (std::set<std::string>{"id", "t", "x", "y", "theta", "vx", "vy", "omega", "wheel_speed",
                                            "odometry_x", "odometry_y", "odometry_theta"}));
  EXPECT_EQ(j["wheel_speed"], json::parse("[[0, 7], [0, 8], [0, 9]]"));
  EXPECT_EQ(j["omega"], json::parse("[0, 6]"));

  sim::ScenarioResult result;
  result.name = "demo";
  result.t_s = 2;
  result.final_states.push_back(sim::RobotState{"r1", 2, {}, {}});
  result.trajectories.push_back(tr);
  result.events.push_back(sim::SimEvent{1.5, "r1", "waypoint", 2, std::nullopt});
  result.events.push_back(sim::SimEvent{1.75, "r1", "contact", std::nullopt, std::string("r2")});
  const json r = to_json(result);
  EXPECT_EQ(keys(r), (std::set<std::string>{"name", "t", "robots", "trajectories", "events"}));
  EXPECT_EQ(r["robots"][0]["id"], "r1");
  EXPECT_EQ(r["trajectories"][0], j);
  EXPECT_EQ(r["events"], json::parse(R"([{"t": 1.5, "robot": "r1", "event": "waypoint", "index": 2},
                                          {"t": 1.75, "robot": "r1", "event": "contact", "with": "r2"}])"));
  EXPECT_EQ(keys(to_json(result, false)), (std::set<std::string>{"name", "t", "robots", "events"}));
}

TEST(Shapes, ParamsAndNumbersRoundTrip) {
  const json p = to_json(sim::preset("paper"));
  EXPECT_EQ(p.size(), sim::RobotParams::names().size());
  EXPECT_EQ(p["k_slip"], 1000.0);
  // Doubles leave at full precision, so a dumped result reads back bit-identical.
  sim::RobotState state;
  state.id = "r";
  state.obs.pose = {0.1, 1.0 / 3.0, -2.0e-17};
  const json back = json::parse(to_json(state).dump());
  EXPECT_EQ(back["pose"][1].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(back["pose"][2].get<double>(), -2.0e-17);
}

// twomr-sim writes to_json(run_scenario(...)); scenario.run answers with scenario_result. Both
// carry the scenario's name, and for the same run they are the same object (scenario.run only adds
// sim when kept and png when drawn).
TEST(Shapes, ScenarioRunAndTwomrSimGiveTheSameResult) {
  const sim::Scenario scenario = sim::parse_scenario(json::parse(R"({
      "name": "straight", "duration": 0.2, "sample_dt": 0.05,
      "robots": [{"id": "r", "model": "newton-euler", "commands": [{"t": 0, "torque": [0, 0.1, -0.1]}]}]})"));
  const sim::ScenarioResult run = sim::run_scenario(scenario);
  const json cli = to_json(run);
  EXPECT_EQ(cli.at("name"), "straight");
  const json server =
      scenario_result(std::nullopt, run.name, run.t_s, run.final_states, &run.trajectories, nullptr, run.events);
  EXPECT_EQ(server, cli);
  EXPECT_EQ(scenario_result(std::nullopt, run.name, run.t_s, run.final_states, nullptr, nullptr, run.events),
            to_json(run, false));
  const std::string png = "PNG";
  const json kept = scenario_result(std::string("s1"), run.name, run.t_s, run.final_states, nullptr, &png, run.events);
  EXPECT_EQ(keys(kept), (std::set<std::string>{"sim", "name", "t", "robots", "png", "events"}));
}

}  // namespace
}  // namespace twomr::protocol
