// Scenario files and simulation configs: parsing with errors that name the field and say how to fix it.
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

// The errors say how to fix the mistake: the field that was meant, the valid names, the value.
std::string message_of(const char* text) {
  try {
    parse_scenario(json::parse(text));
  } catch (const InputError& e) {
    return e.field() + ": " + e.what();
  }
  ADD_FAILURE() << "accepted: " << text;
  return "";
}

TEST(Json, ErrorsSayHowToFixTheMistake) {
  // A spec command starts at "t"; "at" is sim.command's word.
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "commands": [{"at": 0, "torque": [1, 2, 3]}]}]})"),
            "robots[0].commands[0].t: robots[0].commands[0].t is required ('at' is not a field here: did you mean "
            "'t'? a command in a robot spec starts at its time t (s))");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "comands": []}]})"),
            "robots[0].comands: unknown field 'comands' (did you mean 'commands'? valid: commands, controller, drive, id, "
            "model, params, pose, preset)");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "params": {"mass": 3}}]})"),
            "robots[0].params.mass: unknown robot parameter 'mass' (valid: Bm, I_max, Iz, Jm, Jw, L, La, N, Ra, V_max, beta_w, "
            "beta_x, beta_y, g, k_slip, kt, m, mu_r, mu_w, rw)");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "params": {"Ra ": 3}}]})")
                .rfind("robots[0].params.Ra : unknown robot parameter 'Ra ' (did you mean 'Ra'? valid: Bm,", 0),
            0u);
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "preset": "moon"}]})"),
            "robots[0].preset: unknown preset 'moon' (valid: paper)");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "drive": "current"}]})"),
            "robots[0].drive: unknown drive 'current' (valid: torque, voltage)");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "params": {"m": -3}}]})"),
            "robots[0].params.m: parameter m must be positive (got -3)");
  EXPECT_EQ(message_of(R"({"duration": 1, "sample_dt": -0.1, "robots": [{"id": "a"}]})"),
            "sample_dt: sample_dt must be > 0 (got -0.1)");
  EXPECT_EQ(message_of(R"({"duration": 1, "dt": 0.1, "robots": [{"id": "a"}]})"),
            "dt: unknown field 'dt' ('dt' is not a field here: did you mean 'sample_dt'? samples are taken every "
            "sample_dt seconds)");
  EXPECT_EQ(message_of(R"({"duration": 1, "solver": {"rtol": 0}, "robots": [{"id": "a"}]})"),
            "solver.rtol: solver.rtol must be finite and > 0 (got 0)");
  EXPECT_EQ(message_of(R"({"duration": 1, "robots": [{"id": "a", "drive": "voltage",
                                                     "commands": [{"t": 0, "torque": [1, 2, 3]}]}]})"),
            "robots[0].commands[0].torque: this robot has voltage drive: its commands take \"voltage\", not "
            "\"torque\" (or set \"drive\": \"torque\")");
}

// Values are checked where the file is read, with their full path, by the rules of the layer they
// belong to (RobotParams::validate, ValidSolverOptions::check): what a parsed config holds is valid.
TEST(Json, ValuesAreValidatedAtTheBoundaryWithTheFullPath) {
  try {
    parse_simulation_config(json::parse(R"({"solver": {"max_step": -1}, "robots": [{"id": "a"}]})"), "params");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "params.solver.max_step");
    EXPECT_EQ(std::string(e.what()), "params.solver.max_step must be finite and > 0, or 0 for unlimited (got -1)");
  }
  try {
    parse_simulation_config(json::parse(R"({"robots": [{"id": "a"}, {"id": "b", "params": {"Jw": -1e-7}}]})"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "robots[1].params.Jw");
    EXPECT_EQ(std::string(e.what()), "parameter Jw must be zero or positive (got -1e-07)");
  }
  const SimulationConfig config = parse_simulation_config(
      json::parse(R"({"solver": {"rtol": 1e-8, "max_num_steps": 1000}, "robots": [{"id": "a", "params": {"m": 4}}]})"));
  EXPECT_NO_THROW(ValidSolverOptions::check(config.solver));
  EXPECT_EQ(resolve_params(config.robots[0]).m, 4.0);
}

}  // namespace
}  // namespace twomr::sim
