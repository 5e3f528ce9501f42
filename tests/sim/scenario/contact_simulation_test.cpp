// Simulations with a world (docs/model.md "Contact between bodies"): the arena swarm keeps every
// footprint apart and inside the arena within the law's penetration bounds, with the same bytes on
// 1 and 2 threads and however the run is cut; a world too far away to touch changes no bit of a run;
// bad worlds and bad start poses are errors naming the element.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <optional>
#include <stdexcept>

#include "twomr/robot/contact.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

nlohmann::json load_json(const std::string& name) {
  const std::string path = std::string(TWOMR_SOURCE_DIR) + "/scenarios/" + name + ".json";
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return nlohmann::json::parse(in);
}

std::string dump(const Simulation& sim) {
  nlohmann::json j = nlohmann::json::array();
  for (const Trajectory& t : sim.trajectories()) {
    j.push_back({t.id, t.t_s, t.x_m, t.y_m, t.theta_rad, t.vx_m_s, t.vy_m_s, t.omega_rad_s, t.wheel_speed_rad_s});
  }
  for (const RobotState& s : sim.states()) {
    j.push_back({s.id, s.t_s, s.obs.pose, s.obs.velocity, s.obs.wheel_speed_rad_s, s.obs.energy.stored_J,
                 s.obs.energy.supplied_J, s.obs.energy.dissipated_J});
  }
  for (const SimEvent& e : sim.events()) j.push_back({e.t_s, e.robot, e.event, e.with.value_or("")});
  return j.dump();
}

TEST(ContactSimulation, ArenaSwarmStaysApartAndInsideOnAnyThreadsAndCut) {
  const Scenario scenario = parse_scenario(load_json("arena-swarm"));
  ASSERT_EQ(scenario.config.robots.size(), 50u);
  const double duration_s = 20.0;  // twice the file's: the commands go on to 16 s

  Simulation whole(scenario.config);
  whole.advance_to(duration_s);

  ThreadPool pool(2);
  Simulation cut(scenario.config);
  // Uneven cuts, some between samples, some on them.
  double t = 0;
  for (int i = 0; t < duration_s; ++i) {
    t = std::min(duration_s, t + (i % 3 == 0 ? 0.737 : i % 3 == 1 ? 0.25 : 1.0031));
    cut.advance_to(t, &pool);
  }
  EXPECT_TRUE(dump(whole) == dump(cut)) << "1 thread, one advance vs 2 threads, cut";

  const World& world = *scenario.config.world;
  const RobotParams params;  // every robot is the paper's
  const std::vector<Trajectory> runs = whole.trajectories();
  double top_speed = 0;
  for (const Trajectory& run : runs) {
    for (std::size_t k = 0; k < run.size(); ++k) top_speed = std::max(top_speed, std::hypot(run.vx_m_s[k], run.vy_m_s[k]));
  }
  ASSERT_GT(top_speed, 0.5) << "the swarm hardly moves: the test would not see contact";
  // Energy bounds (contact_penetration_bound_m) at the top speed, pushed by up to five robots' wheels.
  const double push_N = 5 * (params.mu_w + params.mu_r) * params.m * params.g;
  const double wall_bound = contact_penetration_bound_m(world.contact, params.m, top_speed, push_N);
  const double pair_bound = contact_penetration_bound_m(world.contact, params.m / 2, 2 * top_speed, push_N);
  const double r = params.body_radius;
  const auto& arena = *world.arena;
  double deepest_pair = 0, deepest_wall = 0;
  for (std::size_t k = 0; k < runs[0].size(); ++k) {
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const double x = runs[i].x_m[k], y = runs[i].y_m[k];
      deepest_wall = std::max({deepest_wall, arena[0] + r - x, x + r - arena[2], arena[1] + r - y, y + r - arena[3]});
      for (std::size_t j = i + 1; j < runs.size(); ++j) {
        deepest_pair = std::max(deepest_pair, 2 * r - std::hypot(runs[j].x_m[k] - x, runs[j].y_m[k] - y));
      }
    }
  }
  EXPECT_GT(deepest_pair, 0.0) << "no two robots ever touched";
  std::size_t contacts = 0, with_world = 0;
  for (const SimEvent& e : whole.events()) {
    contacts += e.event == "contact" ? 1 : 0;
    with_world += e.event == "contact" && e.with && !whole.has_robot(*e.with) ? 1 : 0;
  }
  EXPECT_GT(contacts, 20u);
  EXPECT_GT(with_world, 5u);
  EXPECT_LE(deepest_pair, pair_bound);
  EXPECT_LE(deepest_wall, wall_bound);
}

// Robots 20 m apart and walls a hundred metres off: every robot stays on its own integrator, bit
// for bit as without a world.
TEST(ContactSimulation, WorldOutOfReachChangesNoBit) {
  Scenario scenario = parse_scenario(load_json("multi-robot"));
  for (RobotSpec& robot : scenario.config.robots) {
    robot.pose[0] *= 20;
    robot.pose[1] *= 20;
  }
  Simulation plain(scenario.config);
  plain.advance_to(scenario.duration_s);
  World world;
  world.walls.push_back({"far", {100, -1}, {100, 1}});
  world.obstacles.push_back({"rock", {-100, 0}, 1.0, {}});
  scenario.config.world = world;
  Simulation walled(scenario.config);
  walled.advance_to(scenario.duration_s);
  EXPECT_TRUE(dump(plain) == dump(walled));
}

// The head-on scenario: the two robots meet, push against each other and never sink in beyond the bound.
TEST(ContactSimulation, HeadOnRobotsMeetAndStayApart) {
  const Scenario scenario = parse_scenario(load_json("head-on"));
  Simulation sim(scenario.config);
  sim.advance_to(scenario.duration_s);
  const Trajectory left = sim.trajectory("left"), right = sim.trajectory("right");
  const RobotParams params;
  double closest = 1e9, top_speed = 0;
  for (std::size_t k = 0; k < left.size(); ++k) {
    closest = std::min(closest, std::hypot(right.x_m[k] - left.x_m[k], right.y_m[k] - left.y_m[k]));
    top_speed = std::max(top_speed, std::hypot(left.vx_m_s[k], left.vy_m_s[k]));
  }
  const double bound = contact_penetration_bound_m(scenario.config.world->contact, params.m / 2, 2 * top_speed,
                                                   (params.mu_w + params.mu_r) * params.m * params.g);
  EXPECT_LT(closest, 2 * params.body_radius) << "they never met";
  EXPECT_GE(closest, 2 * params.body_radius - bound);
  // Events: each robot's alternate contact / separated with the other, at the same times for both.
  std::vector<SimEvent> left_events, right_events;
  for (const SimEvent& e : sim.events()) {
    ASSERT_TRUE(e.event == "contact" || e.event == "separated") << e.event;
    (e.robot == "left" ? left_events : right_events).push_back(e);
  }
  ASSERT_FALSE(left_events.empty());
  ASSERT_EQ(left_events.size(), right_events.size());
  for (std::size_t i = 0; i < left_events.size(); ++i) {
    EXPECT_EQ(left_events[i].event, i % 2 == 0 ? "contact" : "separated");
    EXPECT_EQ(left_events[i].with, std::optional<std::string>("right"));
    EXPECT_EQ(right_events[i].with, std::optional<std::string>("left"));
    EXPECT_EQ(left_events[i].t_s, right_events[i].t_s);
    EXPECT_EQ(left_events[i].event, right_events[i].event);
  }
  // Mirror images of each other about x = 0, as the scenario is.
  EXPECT_NEAR(left.x_m.back(), -right.x_m.back(), 1e-6);
  EXPECT_LT(left.x_m.back(), 0.0);
}

void ExpectErrorAt(const std::function<void()>& make, const std::string& field, const std::string& words) {
  try {
    make();
    ADD_FAILURE() << "no error; expected one at " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

nlohmann::json two_robots(nlohmann::json world, double second_x = 1.0) {
  return {{"robots", {{{"id", "a"}, {"pose", {0, 0, 0}}}, {{"id", "b"}, {"pose", {second_x, 0, 0}}}}}, {"world", world}};
}

TEST(ContactSimulation, BadWorldsNameTheElement) {
  auto create = [](const nlohmann::json& j) { return [j] { Simulation sim(parse_simulation_config(j)); }; };
  ExpectErrorAt(create(two_robots({{"walls", {{{"name", "ok"}, {"from", {0, 2}}, {"to", {1, 2}}},
                                              {{"name", "dot"}, {"from", {3, 3}}, {"to", {3, 3}}}}}})),
                "world.walls[1]", "zero length");
  ExpectErrorAt(create(two_robots(nlohmann::json::object(), 0.15)), "robots[1].pose", "overlapping robot 'a'");
  ExpectErrorAt(create(two_robots({{"obstacles", {{{"name", "rock"}, {"disc", {{"center", {1.1, 0}}, {"radius", 0.3}}}}}}})),
                "robots[1].pose", "inside world element 'rock'");
  ExpectErrorAt(create(two_robots({{"walls", {{{"name", "fence"}, {"from", {-1, 0.05}}, {"to", {-0.5, 0.05}}}, {{"name", "rail"}, {"from", {0.5, 0.05}}, {"to", {2, 0.05}}}}}})),
                "robots[1].pose", "touching world element 'rail'");
  ExpectErrorAt(create(two_robots({{"arena", {-0.5, -0.5, 0.5, 0.5}}})), "robots[1].pose", "not inside the arena");
  ExpectErrorAt(create(two_robots({{"obstacles", {{{"name", "bent"}, {"polygon", {{3, 0}, {4, 0}, {3.2, 0.2}, {4, 1}, {3, 1}}}}}}})),
                "world.obstacles[0].polygon", "convex");
  ExpectErrorAt(create(two_robots({{"obstacles", {{{"name", "flat"}, {"polygon", {{3, 0}, {4, 0}, {5, 0}}}}}}})),
                "world.obstacles[0].polygon", "non-degenerate");
  ExpectErrorAt(create(two_robots({{"walls", {{{"name", "w"}, {"from", {0, 2}}, {"to", {1, 2}}},
                                              {{"name", "w"}, {"from", {0, 3}}, {"to", {1, 3}}}}}})),
                "world.walls[1].name", "duplicate");
  ExpectErrorAt(create(two_robots({{"contact", {{"stiffness", -1}}}})), "world.contact.stiffness", "> 0");
  ExpectErrorAt(create(two_robots({{"arena", {1, 0, 0, 1}}})), "world.arena", "x0 < x1");
  ExpectErrorAt(create(two_robots({{"obstacles", {{{"name", "both"}, {"disc", {{"center", {3, 0}}, {"radius", 1}}}, {"polygon", {{3, 0}, {4, 0}, {4, 1}}}}}}})),
                "world.obstacles[0]", "exactly one");
  ExpectErrorAt(create(two_robots({{"wall", nlohmann::json::array()}})), "world.wall", "walls");
  // The C++ entry point checks a world it is handed, too.
  SimulationConfig config;
  config.robots.resize(1);
  config.robots[0].id = "solo";
  World world;
  world.walls.push_back({"", {0, 1}, {1, 1}});
  config.world = world;
  ExpectErrorAt([&] { Simulation sim(config); }, "world.walls[0].name", "must not be empty");
}

}  // namespace
}  // namespace twomr::sim
