// Issue 12 over a real connection: velocity and waypoint commands in sim.command, the firmware's
// fields in every robot state, sim.event notifications to subscribers, events in sim.trajectory
// and scenario.run, and the errors of bad commands naming their field.
#include <gtest/gtest.h>

#include <cmath>

#include "server_test_util.hpp"

namespace twomr::server::testing {
namespace {

class Control : public ServerFixture {};

json voltage_robot(const std::string& id) {
  // High wheel friction: no slip, so the path is reached where the odometry says.
  return json{{"id", id}, {"drive", "voltage"}, {"params", {{"mu_w", 50}}}};
}

TEST_F(Control, WaypointsGiveEventsToSubscribersAndInTheTrajectory) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {voltage_robot("r")}}, {"sample_dt", 0.01}}));
  const std::string sub = c->result("sim.subscribe", {{"sim", sim}, {"every", 10}}).at("subscription");
  EXPECT_EQ(c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"waypoints", {{0.2, 0}, {0.2, 0.1}}},
                                      {"speed", 0.3}, {"tolerance", 0.02}}),
            json({{"t", 0.0}}));
  const json stepped = c->result("sim.step", {{"sim", sim}, {"dt", 4.0}});
  const json& state = stepped.at("robots").at(0);
  EXPECT_EQ(state.at("control"), "path");
  EXPECT_EQ(state.at("saturated"), false);
  EXPECT_EQ(state.at("target").size(), 3u);
  EXPECT_NEAR(state.at("odometry").at(0).get<double>(), state.at("pose").at(0).get<double>(), 1e-3);
  EXPECT_NEAR(state.at("odometry").at(1).get<double>(), 0.1, 0.02);

  std::vector<json> events;
  for (const json& n : c->notifications) {
    if (n.at("method") == "sim.event") events.push_back(n.at("params"));
  }
  ASSERT_EQ(events.size(), 3u);
  const char* kinds[] = {"waypoint", "waypoint", "arrived"};
  const int indices[] = {0, 1, 1};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(events[i].at("sim"), sim);
    EXPECT_EQ(events[i].at("subscription"), sub);
    EXPECT_EQ(events[i].at("robot"), "r");
    EXPECT_EQ(events[i].at("event"), kinds[i]);
    EXPECT_EQ(events[i].at("index"), indices[i]);
    if (i > 0) {
      EXPECT_GE(events[i].at("t").get<double>(), events[i - 1].at("t").get<double>());
    }
  }
  const json trajectory = c->result("sim.trajectory", {{"sim", sim}, {"robot", "r"}});
  ASSERT_EQ(trajectory.at("events").size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(trajectory.at("events").at(i).at("t"), events[i].at("t"));
    EXPECT_EQ(trajectory.at("events").at(i).at("event"), kinds[i]);
  }
  const json& columns = trajectory.at("robots").at(0);
  EXPECT_EQ(columns.at("odometry_x").size(), columns.at("x").size());
  EXPECT_EQ(columns.at("odometry_theta").size(), columns.at("theta").size());
  c->result("sim.destroy", {{"sim", sim}});
}

TEST_F(Control, VelocityCommandsInBothFramesAndScenarioEvents) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {voltage_robot("r")}}}));
  c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"velocity", {0.1, 0, 0}}, {"frame", "world"}});
  const json state = c->result("sim.step", {{"sim", sim}, {"dt", 2.0}}).at("robots").at(0);
  EXPECT_EQ(state.at("control"), "velocity");
  EXPECT_NEAR(state.at("velocity").at(0).get<double>(), 0.1, 1e-3);
  // A raw command takes the wheels out of closed loop.
  c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"voltage", {0, 0, 0}}});
  EXPECT_EQ(c->result("sim.state", {{"sim", sim}}).at("robots").at(0).at("control"), "open-loop");
  c->result("sim.destroy", {{"sim", sim}});

  json scenario = {{"duration", 3.0},
                   {"robots", {{{"id", "p"}, {"drive", "voltage"}, {"params", {{"mu_w", 50}}},
                                {"commands", {{{"t", 0}, {"waypoints", {{0.2, 0.0}}}}}}}}}};
  const json result = c->result("scenario.run", {{"scenario", scenario}});
  ASSERT_EQ(result.at("events").size(), 2u);
  EXPECT_EQ(result.at("events").at(1).at("event"), "arrived");
  EXPECT_EQ(result.at("events").at(1).at("robot"), "p");
}

TEST_F(Control, BadCommandsNameTheField) {
  auto c = connect();
  json fast = voltage_robot("fast");
  fast["controller"] = {{"max_angular_accel_rad_s2", 0}};
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {voltage_robot("r"), fast}}}));
  auto data_of = [&](json params) {
    params["sim"] = sim;
    params["robot"] = "r";
    const json e = c->error("sim.command", params);
    EXPECT_EQ(e.at("code"), -32602) << e.dump();
    return e.at("data");
  };
  EXPECT_EQ(data_of({{"velocity", {1, 0, 0}}, {"frame", "robot"}}), "frame");
  EXPECT_EQ(data_of({{"waypoints", json::array()}}), "waypoints");
  EXPECT_EQ(data_of({{"waypoints", {{1, 2}}}, {"speed", -0.1}}), "speed");
  EXPECT_EQ(data_of({{"waypoints", {{1, 2}, {1}}}}), "waypoints[1]");
  EXPECT_EQ(data_of({{"waypoints", {{1, "a"}}}}), "waypoints[0][1]");
  EXPECT_EQ(data_of({{"velocity", {1, 0, 0}}, {"voltage", {0, 0, 0}}}), "voltage");
  EXPECT_EQ(data_of({{"velocity", {1, 0}}}), "velocity");
  // Non-finite: a number beyond double range names its field too.
  c->send_line(R"({"jsonrpc":"2.0","id":77,"method":"sim.command","params":{"sim":")" + sim +
               R"(","robot":"r","velocity":[0,1e999,0]}})");
  const json answer = json::parse(*c->read_line());
  EXPECT_EQ(answer.at("error").at("code"), -32602);
  EXPECT_EQ(answer.at("error").at("data"), "velocity[1]");
  // Beyond what the motors reach: accepted, and the state shows it.
  c->result("sim.command", {{"sim", sim}, {"robot", "fast"}, {"velocity", {0, 0, 50}}});
  EXPECT_EQ(c->result("sim.step", {{"sim", sim}, {"dt", 1.0}}).at("robots").at(1).at("saturated"), true);
  c->result("sim.destroy", {{"sim", sim}});
}

}  // namespace
}  // namespace twomr::server::testing
