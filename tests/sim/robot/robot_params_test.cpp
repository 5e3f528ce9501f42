// RobotParams by name, validation naming the parameter, presets, drive and model names.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "twomr/robot/robot.hpp"

namespace twomr::sim {
namespace {

TEST(RobotParams, NamesFollowModelSpecOrder) {
  const std::vector<std::string> expected = {"m",  "Iz", "L",  "mu_w", "mu_r", "g",      "k_slip", "rw",    "N",
                                             "Jm", "Jw", "Bm", "La",   "Ra",   "kt",     "beta_x", "beta_y", "beta_w",
                                             "V_max", "I_max"};
  EXPECT_EQ(RobotParams::names(), expected);
  EXPECT_EQ(RobotParams{}.to_map().size(), expected.size());
}

TEST(RobotParams, PaperPresetIsModelSpecSection5) {
  const RobotParams& p = preset("paper");
  const std::map<std::string, double> table = {
      {"m", 9.5},     {"Iz", 0.17},   {"L", 0.05},     {"mu_w", 0.26},   {"mu_r", 0.09},   {"g", 9.81},
      {"k_slip", 1000}, {"rw", 0.04}, {"N", 16},       {"Jm", 1.0e-5},   {"Jw", 2.4e-4},   {"Bm", 5.0e-6},
      {"La", 5.0e-4}, {"Ra", 1.3},    {"kt", 0.04},    {"beta_x", 1.0},  {"beta_y", 1.0},  {"beta_w", 0.1},
      {"V_max", 12.0}, {"I_max", 5.0}};
  EXPECT_EQ(p.to_map(), table);
  EXPECT_NO_THROW(p.validate());
  EXPECT_EQ(presets().count("paper"), 1u);
}

TEST(RobotParams, GetAndSetByName) {
  RobotParams p;
  for (const std::string& name : RobotParams::names()) {
    p.set(name, p.get(name) * 2);
  }
  EXPECT_EQ(p.m, 19.0);
  EXPECT_EQ(p.beta_w, 0.2);
  EXPECT_EQ(p.get("kt"), 0.08);
}

TEST(RobotParams, UnknownNameIsInputErrorNamingIt) {
  RobotParams p;
  try {
    p.set("mass", 1);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "mass");
    EXPECT_EQ(std::string(e.what()),
              "unknown robot parameter 'mass' (valid: Bm, I_max, Iz, Jm, Jw, L, La, N, Ra, V_max, beta_w, beta_x, beta_y, g, "
              "k_slip, kt, m, mu_r, mu_w, rw)");
  }
  try {
    p.get("jw");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "jw");
    EXPECT_EQ(std::string(e.what()).rfind("unknown robot parameter 'jw' (did you mean 'Jw'? valid: Bm,", 0), 0u)
        << e.what();
  }
}

TEST(RobotParams, ValidationNamesTheParameter) {
  struct Case {
    std::string name;
    double value;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const Case& c : std::vector<Case>{{"m", 0}, {"m", -9.5}, {"Iz", nan}, {"L", inf}, {"rw", 0},
                                         {"beta_x", -0.1}, {"Jw", -1}, {"Bm", nan}, {"kt", 0}, {"g", -inf}}) {
    RobotParams p;
    p.set(c.name, c.value);
    try {
      p.validate("robots[3].params.");
      FAIL() << c.name << " = " << c.value << " must be rejected";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "robots[3].params." + c.name);
      EXPECT_NE(std::string(e.what()).find(c.name), std::string::npos) << e.what();
    }
  }
}

TEST(RobotParams, FrictionAndWheelInertiaMayBeZero) {
  RobotParams p;
  for (const char* name : {"beta_x", "beta_y", "beta_w", "Bm", "Jw"}) p.set(name, 0);
  EXPECT_NO_THROW(p.validate());
}

TEST(RobotParams, UnknownPresetIsInputError) {
  try {
    preset("moon");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "preset");
    EXPECT_EQ(std::string(e.what()), "unknown preset 'moon' (valid: paper)");
  }
}

// resolve_robot_params is the one way from user input (preset + overrides) to parameters: it
// names every field under the path it is given, and lists the valid names.
TEST(RobotParams, ResolveNamesTheFieldUnderThePath) {
  EXPECT_EQ(resolve_robot_params("paper", {{"m", 12}, {"beta_w", 0}})->m, 12.0);
  struct Case {
    std::string preset;
    std::map<std::string, double> overrides;
    std::string path, field, message;
  };
  for (const Case& c : std::vector<Case>{
           {"moon", {}, "robots[1]", "robots[1].preset", "unknown preset 'moon' (valid: paper)"},
           {"paper", {{"m", -9.5}}, "robots[1]", "robots[1].params.m", "parameter m must be positive (got -9.5)"},
           {"paper", {{"Jw", -1e-7}}, "", "params.Jw", "parameter Jw must be zero or positive (got -1e-07)"},
           {"paper", {{"N", -4000060}}, "", "params.N", "parameter N must be positive (got -4000060)"},
           {"paper", {{"Ra", std::nan("")}}, "", "params.Ra", "parameter Ra must be finite (got nan)"},
           {"paper", {{"friction", 0.2}}, "robots[0]", "robots[0].params.friction",
            "unknown robot parameter 'friction' (valid: Bm, I_max, Iz, Jm, Jw, L, La, N, Ra, V_max, beta_w, beta_x, beta_y, g, k_slip, kt, "
            "m, mu_r, mu_w, rw)"}}) {
    try {
      resolve_robot_params(c.preset, c.overrides, c.path);
      ADD_FAILURE() << c.field << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), c.field);
      EXPECT_EQ(std::string(e.what()), c.message);
    }
  }
}

TEST(RobotParams, DriveAndModelNamesRoundTrip) {
  EXPECT_EQ(parse_drive("torque"), Drive::torque);
  EXPECT_EQ(parse_drive("voltage"), Drive::voltage);
  EXPECT_EQ(to_string(Drive::voltage), "voltage");
  EXPECT_EQ(parse_model_kind("bond-graph"), ModelKind::bond_graph);
  EXPECT_EQ(parse_model_kind("newton-euler"), ModelKind::newton_euler);
  EXPECT_EQ(to_string(ModelKind::newton_euler), "newton-euler");
  try {
    parse_drive("current");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "drive");
    EXPECT_EQ(std::string(e.what()), "unknown drive 'current' (valid: torque, voltage)");
  }
  try {
    parse_model_kind("lagrange");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "model");
  }
}

TEST(RobotParams, FactoryRejectsInvalidParamsNamingThem) {
  RobotParams p;
  p.Ra = -1;
  try {
    make_robot_model(ModelKind::newton_euler, Drive::voltage, p);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "Ra");
  }
}

}  // namespace
}  // namespace twomr::sim
