// JSON shapes of docs/protocol.md "Data shapes": parsing with errors that name the field, and output keys.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "twomr/scenario/json.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

std::set<std::string> keys(const json& j) {
  std::set<std::string> result;
  for (const auto& [key, value] : j.items()) result.insert(key);
  return result;
}

TEST(Json, RobotSpecDefaultsAndFullForm) {
  const RobotSpec minimal = parse_robot_spec(json::parse(R"({"id": "r1"})"), "robots[0]");
  EXPECT_EQ(minimal.id, "r1");
  EXPECT_EQ(minimal.preset, "paper");
  EXPECT_EQ(minimal.drive, Drive::torque);
  EXPECT_EQ(minimal.model, ModelKind::bond_graph);
  EXPECT_EQ(minimal.pose, (Pose{0, 0, 0}));
  EXPECT_TRUE(minimal.commands.empty());
  EXPECT_TRUE(minimal.params.empty());

  const RobotSpec full = parse_robot_spec(json::parse(R"({
      "id": "r2", "preset": "paper", "params": {"m": 12, "beta_w": 0},
      "pose": [1, -2, 0.5], "drive": "voltage", "model": "newton-euler",
      "commands": [{"t": 0.5, "voltage": [1, 2, 3]}, {"t": 0, "voltage": [0, 0, 0]}]})"),
                                          "robots[1]");
  EXPECT_EQ(full.params.at("m"), 12.0);
  EXPECT_EQ(full.params.at("beta_w"), 0.0);
  EXPECT_EQ(full.pose, (Pose{1, -2, 0.5}));
  EXPECT_EQ(full.drive, Drive::voltage);
  EXPECT_EQ(full.model, ModelKind::newton_euler);
  ASSERT_EQ(full.commands.size(), 2u);
  EXPECT_EQ(full.commands[0].t_s, 0.5);
  EXPECT_EQ(full.commands[0].value, (Vec3{1, 2, 3}));
}

TEST(Json, ScenarioDefaults) {
  const Scenario s = parse_scenario(json::parse(R"({"duration": 2, "robots": [{"id": "a"}]})"));
  EXPECT_EQ(s.duration_s, 2.0);
  EXPECT_EQ(s.config.sample_dt_s, 0.01);
  EXPECT_EQ(s.config.solver.rtol, 1e-6);
  EXPECT_EQ(s.config.solver.atol, 1e-9);
  EXPECT_EQ(s.config.solver.max_step_s, 0.0);  // unlimited
  const SimulationConfig c = parse_simulation_config(
      json::parse(R"({"name": "x", "sample_dt": 0.02, "solver": {"rtol": 1e-8, "max_step": 0.001},
                      "robots": [{"id": "a"}]})"));
  EXPECT_EQ(c.name, "x");
  EXPECT_EQ(c.sample_dt_s, 0.02);
  EXPECT_EQ(c.solver.rtol, 1e-8);
  EXPECT_EQ(c.solver.max_step_s, 0.001);
}

struct BadInput {
  const char* text;
  const char* field;
};

TEST(Json, ErrorsNameTheFieldAndTheRobot) {
  const std::vector<BadInput> cases = {
      {R"({"duration": 1, "robots": [{"id": "a"}, {"id": "b", "params": {"mass": 3}}]})", "robots[1].params.mass"},
      {R"({"duration": 1, "robots": [{"id": "a", "params": {"m": -3}}]})", "robots[0].params.m"},
      {R"({"duration": 1, "robots": [{"id": "a", "params": {"m": "heavy"}}]})", "robots[0].params.m"},
      {R"({"duration": 1, "robots": [{"id": "a", "params": [1, 2]}]})", "robots[0].params"},
      {R"({"duration": 1, "robots": [{"id": "a", "colour": "red"}]})", "robots[0].colour"},
      {R"({"duration": 1, "robots": [{"preset": "paper"}]})", "robots[0].id"},
      {R"({"duration": 1, "robots": [{"id": 7}]})", "robots[0].id"},
      {R"({"duration": 1, "robots": [{"id": ""}]})", "robots[0].id"},
      {R"({"duration": 1, "robots": [{"id": "a"}, {"id": "a"}]})", "robots[1].id"},
      {R"({"duration": 1, "robots": [{"id": "a", "preset": "moon"}]})", "robots[0].preset"},
      {R"({"duration": 1, "robots": [{"id": "a", "drive": "steam"}]})", "robots[0].drive"},
      {R"({"duration": 1, "robots": [{"id": "a", "model": "lagrange"}]})", "robots[0].model"},
      {R"({"duration": 1, "robots": [{"id": "a", "pose": [0, 0]}]})", "robots[0].pose"},
      {R"({"duration": 1, "robots": [{"id": "a", "pose": [0, "y", 0]}]})", "robots[0].pose[1]"},
      {R"({"duration": 1, "robots": [{"id": "a", "commands": [{"t": 0, "torque": [1, 2, 3]},
                                                            {"t": 1, "voltage": [1, 2, 3]}]}]})",
       "robots[0].commands[1].voltage"},
      {R"({"duration": 1, "robots": [{"id": "a", "drive": "voltage", "commands": [{"t": 0, "torque": [1, 2, 3]}]}]})",
       "robots[0].commands[0].torque"},
      {R"({"duration": 1, "robots": [{"id": "a", "drive": "voltage", "commands": [{"t": 0}]}]})",
       "robots[0].commands[0].voltage"},
      {R"({"duration": 1, "robots": [{"id": "a", "commands": [{"torque": [1, 2, 3]}]}]})", "robots[0].commands[0].t"},
      {R"({"duration": 1, "robots": [{"id": "a", "commands": [{"t": -1, "torque": [1, 2, 3]}]}]})",
       "robots[0].commands[0].t"},
      {R"({"duration": 1, "robots": [{"id": "a", "commands": [{"t": 0, "torque": [1, 2, 3], "at": 4}]}]})",
       "robots[0].commands[0].at"},
      {R"({"duration": 1, "robots": [{"id": "a", "commands": {"t": 0}}]})", "robots[0].commands"},
      {R"({"duration": 1, "robots": {"id": "a"}})", "robots"},
      {R"({"duration": 1})", "robots"},
      {R"({"robots": []})", "duration"},
      {R"({"duration": 0, "robots": []})", "duration"},
      {R"({"duration": "long", "robots": []})", "duration"},
      {R"({"duration": 1, "sample_dt": -0.01, "robots": []})", "sample_dt"},
      {R"({"duration": 1, "solver": {"rtol": "tight"}, "robots": []})", "solver.rtol"},
      {R"({"duration": 1, "solver": {"atol": 0}, "robots": []})", "solver.atol"},
      {R"({"duration": 1, "solver": {"max_step": -1}, "robots": []})", "solver.max_step"},
      {R"({"duration": 1, "solver": {"method": "rk4"}, "robots": []})", "solver.method"},
      {R"({"duration": 1, "robot": [], "robots": []})", "robot"},
  };
  for (const BadInput& c : cases) {
    try {
      parse_scenario(json::parse(c.text));
      ADD_FAILURE() << "accepted: " << c.text;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.field) << c.text << "\n" << e.what();
    }
  }
}

TEST(Json, PathPrefixAppliesToEveryField) {
  try {
    parse_simulation_config(json::parse(R"({"robots": [{"id": "a", "params": {"Ra": 0}}]})"), "params");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "params.robots[0].params.Ra");
  }
  // sim.create's params carry no duration.
  EXPECT_THROW(parse_simulation_config(json::parse(R"({"duration": 1, "robots": []})")), InputError);
}

TEST(Json, RobotStateHasProtocolShape) {
  RobotState state;
  state.id = "r1";
  state.t_s = 0.5;
  state.obs.pose = {1, 2, 3};
  state.obs.velocity = {4, 5, 6};
  state.obs.wheel_speed_rad_s = {7, 8, 9};
  state.obs.current_A = {0.1, 0.2, 0.3};
  state.obs.slip_m_s = {-1, 0, 1};
  state.obs.energy = {10, 20, 12};
  const json j = to_json(state);
  EXPECT_EQ(keys(j), (std::set<std::string>{"id", "t", "pose", "velocity", "wheel_speed", "current", "slip", "energy"}));
  EXPECT_EQ(j["id"], "r1");
  EXPECT_EQ(j["t"], 0.5);
  EXPECT_EQ(j["pose"], json::parse("[1, 2, 3]"));
  EXPECT_EQ(j["velocity"], json::parse("[4, 5, 6]"));
  EXPECT_EQ(j["wheel_speed"], json::parse("[7, 8, 9]"));
  EXPECT_EQ(j["current"], json::parse("[0.1, 0.2, 0.3]"));
  EXPECT_EQ(j["slip"], json::parse("[-1, 0, 1]"));
  EXPECT_EQ(j["energy"], json::parse(R"({"stored": 10, "supplied": 20, "dissipated": 12})"));
}

// protocol's text writer emits the members in for_each_member's order and relies on it being
// the order in which nlohmann dumps the object to_json builds (ascending keys).
TEST(Json, RobotStateMembersAreListedInDumpOrder) {
  const RobotState state;
  std::vector<std::string> listed;
  std::vector<std::string> energy_listed;
  for_each_member(state, [&](const char* key, const auto& value) {
    listed.emplace_back(key);
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, EnergyState>) {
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

TEST(Json, TrajectoryAndScenarioResultHaveProtocolShape) {
  Trajectory tr;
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
  EXPECT_EQ(keys(j), (std::set<std::string>{"id", "t", "x", "y", "theta", "vx", "vy", "omega", "wheel_speed"}));
  EXPECT_EQ(j["wheel_speed"], json::parse("[[0, 7], [0, 8], [0, 9]]"));
  EXPECT_EQ(j["omega"], json::parse("[0, 6]"));

  ScenarioResult result;
  result.name = "demo";
  result.t_s = 2;
  result.final_states.push_back(RobotState{"r1", 2, {}});
  result.trajectories.push_back(tr);
  const json r = to_json(result);
  EXPECT_EQ(keys(r), (std::set<std::string>{"name", "t", "robots", "trajectories"}));
  EXPECT_EQ(r["robots"][0]["id"], "r1");
  EXPECT_EQ(r["trajectories"][0], j);
  EXPECT_EQ(keys(to_json(result, false)), (std::set<std::string>{"name", "t", "robots"}));
}

TEST(Json, ParamsAndNumbersRoundTrip) {
  const json p = to_json(preset("paper"));
  EXPECT_EQ(p.size(), RobotParams::names().size());
  EXPECT_EQ(p["k_slip"], 1000.0);
  // Doubles leave at full precision, so a dumped result reads back bit-identical.
  RobotState state;
  state.id = "r";
  state.obs.pose = {0.1, 1.0 / 3.0, -2.0e-17};
  const json back = json::parse(to_json(state).dump());
  EXPECT_EQ(back["pose"][1].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(back["pose"][2].get<double>(), -2.0e-17);
}

}  // namespace
}  // namespace twomr::sim
