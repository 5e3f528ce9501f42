// Parameter errors (docs/model.md "Parameters"): every parameter must be finite and positive, except that
// beta_x, beta_y, beta_w, Bm and Jw may be zero; anything else is an InputError that names the
// parameter, whichever way the robot is built (make_robot_model for either model and drive, the
// bond-graph builders, a Simulation's robot spec, whose field is the full path).
#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/robot/twomr_bond_graph.hpp"

namespace twomr::sim {
namespace {

const std::set<std::string> kMayBeZero = {"beta_x", "beta_y", "beta_w", "Bm", "Jw"};
constexpr ModelKind kKinds[] = {ModelKind::bond_graph, ModelKind::newton_euler};
constexpr Drive kDrives[] = {Drive::torque, Drive::voltage};

// The field is the parameter itself or a path ending in it ("params.m").
bool NamesParameter(const std::string& field, const std::string& name) {
  return field == name || (field.size() > name.size() && field.ends_with("." + name));
}

template <class Build>
void ExpectRejected(Build&& build, const std::string& name, const std::string& what) {
  try {
    build();
    ADD_FAILURE() << what << ": accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(NamesParameter(e.field(), name)) << what << ": field '" << e.field() << "'";
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << what << ": message '" << e.what() << "'";
  }
}

TEST(TwomrParams, TheBriefsThreeCasesThrowInputErrorNamingTheParameter) {
  for (ModelKind kind : kKinds) {
    for (Drive drive : kDrives) {
      const std::string where = to_string(kind) + "/" + to_string(drive);
      RobotParams negative_mass;
      negative_mass.m = -9.5;
      ExpectRejected([&] { make_robot_model(kind, drive, negative_mass); }, "m", where + " m = -9.5");
      RobotParams nan_inertia;
      nan_inertia.Iz = std::numeric_limits<double>::quiet_NaN();
      ExpectRejected([&] { make_robot_model(kind, drive, nan_inertia); }, "Iz", where + " Iz = NaN");
      RobotParams zero_radius;
      zero_radius.rw = 0.0;
      ExpectRejected([&] { make_robot_model(kind, drive, zero_radius); }, "rw", where + " rw = 0");
    }
  }
}

TEST(TwomrParams, EveryParameterIsCheckedBothModelsBothDrives) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const std::string& name : RobotParams::names()) {
    for (ModelKind kind : kKinds) {
      for (Drive drive : kDrives) {
        const std::string where = to_string(kind) + "/" + to_string(drive) + " " + name;
        for (double bad : {-1.0, nan, inf, -inf}) {
          RobotParams p;
          p.set(name, bad);
          ExpectRejected([&] { make_robot_model(kind, drive, p); }, name, where + " = " + std::to_string(bad));
        }
        RobotParams zero;
        zero.set(name, 0.0);
        if (kMayBeZero.count(name)) {
          EXPECT_NO_THROW(make_robot_model(kind, drive, zero)) << where << " = 0 is allowed";
        } else {
          ExpectRejected([&] { make_robot_model(kind, drive, zero); }, name, where + " = 0");
        }
      }
    }
  }
}

TEST(TwomrParams, BondGraphBuildersRejectBadParameters) {
  RobotParams p;
  p.rw = 0.0;
  for (Drive drive : kDrives) {
    ExpectRejected([&] { make_bond_graph_robot(drive, p); }, "rw", "make_bond_graph_robot");
    ExpectRejected([&] { build_twomr_bond_graph(drive, p); }, "rw", "build_twomr_bond_graph");
    ExpectRejected([&] { describe_twomr_bond_graph(drive, p); }, "rw", "describe_twomr_bond_graph");
  }
}

// A zero wheel inertia, motor friction and body drag are physical limits the model must run with:
// the shaft inertia Jm + Jw/N^2 stays positive and the friction laws still dissipate.
TEST(TwomrParams, ZeroAllowedParametersStillSimulate) {
  RobotParams p;
  for (const std::string& name : kMayBeZero) p.set(name, 0.0);
  for (ModelKind kind : kKinds) {
    auto robot = make_robot_model(kind, Drive::torque, p);
    robot->set_input({0.2, 0.5, -0.3});
    Integrator integrator(*robot, 0.0, robot->initial_state(Pose{0, 0, 0}), SolverOptions{});
    ASSERT_NO_THROW(integrator.advance_to(0.5)) << to_string(kind);
    const RobotObservation o = robot->observe(0.5, integrator.x());
    EXPECT_GT(std::abs(o.velocity[2]), 0.0) << to_string(kind);
    EXPECT_GT(o.energy.dissipated_J, 0.0) << to_string(kind);
  }
}

TEST(TwomrParams, SimulationNamesTheRobotAndTheParameter) {
  SimulationConfig config;
  RobotSpec good;
  good.id = "good";
  RobotSpec bad;
  bad.id = "bad";
  bad.model = ModelKind::bond_graph;
  bad.params = {{"rw", 0.0}};
  config.robots = {good, bad};
  try {
    Simulation sim(config);
    ADD_FAILURE() << "rw = 0 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "robots[1].params.rw");
  }
  config.robots[1].params = {{"m", -1.0}};
  config.robots[1].model = ModelKind::newton_euler;
  try {
    Simulation sim(config);
    ADD_FAILURE() << "m = -1 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "robots[1].params.m");
  }
}

}  // namespace
}  // namespace twomr::sim
