// Simulations that run for days and steps that can be stopped (issue 13): a simulation keeps a
// window of its latest max_samples robot-samples, so a run without an end goes on until paused
// (it used to stop with reason "error" once max_samples were recorded: at t = 625 s for 64 robots
// by default, here at a bounded size), sim.trajectory says from which t it still has samples, and
// the memory budget is charged for the window only. sim.pause (and sim.destroy) interrupt a
// sim.step at its next slice, and sim.list shows a stepping simulation as such.
#include "server_test_util.hpp"

#include <cmath>

#include "twomr/protocol/results.hpp"
#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server::testing {
namespace {

json ne_robots(int n) {
  json robots = json::array();
  for (int k = 0; k < n; ++k) {
    std::string id = std::to_string(k);
    id.insert(0, 1, 'r');
    robots.push_back(robot(id, "newton-euler", 0.2 * k, 1, -1));
  }
  return robots;
}

json bg_robots(int n) {
  json robots = ne_robots(n);
  for (json& r : robots) r["model"] = "bond-graph";
  return robots;
}

// The same robots in this process, for the bit-for-bit reference.
sim::SimulationConfig ne_config(int n, double sample_dt, sim::ModelKind model = sim::ModelKind::newton_euler) {
  sim::SimulationConfig config;
  config.sample_dt_s = sample_dt;
  for (int k = 0; k < n; ++k) {
    sim::RobotSpec spec;
    spec.id = std::to_string(k);
    spec.id.insert(0, 1, 'r');  // not "r" + ...: GCC 12 warns (-Wrestrict) about that, wrongly
    spec.model = model;
    spec.commands = {sim::Command{0.0, {0.2 * k, 1, -1}}};
    config.robots.push_back(spec);
  }
  return config;
}

// Every sample of every robot, in the answer's shape (doubles as JSON round-trip exactly).
json columns_of(const std::vector<sim::Trajectory>& trajectories) {
  json out = json::array();
  for (const sim::Trajectory& t : trajectories) out.push_back(protocol::to_json(t));
  return out;
}

json listed(TestClient& c, const std::string& sim) {
  const json list = c.result("sim.list");
  for (const json& s : list.at("simulations")) {
    if (s.at("sim") == sim) return s;
  }
  return json::object();
}

std::string state_of(TestClient& c, const std::string& sim) { return listed(c, sim).value("state", "gone"); }

// Polls sim.list until `sim` shows `state` (bounded: the condition, not the time, is asserted).
bool wait_for_state(TestClient& c, const std::string& sim, const std::string& state) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < deadline) {
    if (state_of(c, sim) == state) return true;
    std::this_thread::sleep_for(2ms);
  }
  return false;
}

class Window : public ServerFixture {};

TEST_F(Window, ARunWithoutAnEndGoesOnPastMaxSamplesUntilPaused) {
  ServerConfig config = quiet_config();
  config.limits.max_samples = 1000;  // two robots: a window of 500 samples each, 0.499 s at 1 ms
  start(config);
  auto c = connect();
  auto observer = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", ne_robots(2)}, {"sample_dt", 0.001}}));
  c->result("sim.run", {{"sim", sim}});
  // Six windows' worth of samples: the run used to end here with reason "error" at t = 0.499.
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  json seen = listed(*observer, sim);
  while (seen.at("t") < 3.0 && seen.at("running") == true && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(2ms);
    seen = listed(*observer, sim);
  }
  ASSERT_GE(seen.at("t"), 3.0) << "the run stopped: " << seen.dump();
  EXPECT_EQ(seen.at("state"), "running");
  const double paused_t = c->result("sim.pause", {{"sim", sim}}).at("t");
  const json finished = c->notification("sim.finished");
  EXPECT_EQ(finished.at("params").at("reason"), "paused") << finished.dump();
  EXPECT_EQ(finished.at("params").at("t"), paused_t);

  // The latest 500 samples of each robot, bit for bit what an in-process run to that t records.
  sim::Simulation reference(ne_config(2, 0.001));
  reference.advance_to(paused_t);
  const std::vector<double> all_t = reference.trajectory("r0").t_s;
  const double from_t = all_t[all_t.size() - 500];
  const json window = c->result("sim.trajectory", {{"sim", sim}});
  EXPECT_EQ(window.at("from_t"), from_t);
  EXPECT_EQ(window.at("robots"), columns_of(reference.trajectories(from_t)));
  EXPECT_EQ(window.at("robots").at(1).at("t").size(), 500u);
  // since and stride work within the window, and a since before it gives the whole window.
  const json tail = c->result("sim.trajectory", {{"sim", sim}, {"robot", "r1"}, {"since", paused_t - 0.1}, {"stride", 7}});
  EXPECT_EQ(tail.at("from_t"), from_t);
  EXPECT_EQ(tail.at("robots"), columns_of({reference.trajectory("r1", paused_t - 0.1, 7)}));

  // Still usable: steps of any length are no longer refused for max_samples, and runs go on too.
  const json stepped = c->result("sim.step", {{"sim", sim}, {"dt", 2.0}});
  reference.advance_to(paused_t + 2.0);
  EXPECT_EQ(stepped.at("t"), reference.t());
  EXPECT_FALSE(stepped.contains("interrupted"));
  const std::vector<double> later_t = reference.trajectory("r0").t_s;
  const json later = c->result("sim.trajectory", {{"sim", sim}});
  EXPECT_EQ(later.at("from_t"), later_t[later_t.size() - 500]);
  EXPECT_EQ(later.at("robots"), columns_of(reference.trajectories(later_t[later_t.size() - 500])));
  c->result("sim.run", {{"sim", sim}, {"duration", 1.5}});
  EXPECT_EQ(c->notification("sim.finished").at("params").at("reason"), "done");
  // A scenario answers with every sample: it must still fit in max_samples.
  const json e = c->error("scenario.run", {{"scenario", {{"duration", 1}, {"sample_dt", 0.001}, {"robots", ne_robots(2)}}}});
  EXPECT_EQ(e.at("data"), "max_samples");
  EXPECT_EQ(c->result("sim.trajectory", {{"sim", sim}, {"robot", "r0"}}).at("robots").at(0).at("t").size(), 500u);
}


TEST_F(Window, TheMemoryBudgetIsChargedForTheWindowOnly) {
  ServerConfig config = quiet_config();
  config.limits.memory_budget_mb = 1;
  config.limits.max_samples = 800;  // ten robots: 80 samples each (and one chunk of 32 in flight)
  config.limits.max_simulations = 8;
  start(config);
  auto c = connect();
  // 200 s at 0.1 s records 2,001 samples of 10 robots, 2.4 MB if all were kept; the window of each
  // of two simulations is about 0.44 MB, robots included, so both fit and stay within it.
  std::vector<std::string> sims;
  for (int k = 0; k < 2; ++k) {
    sims.push_back(sim_of(c->result("sim.create", {{"robots", ne_robots(10)}, {"sample_dt", 0.1}})));
    EXPECT_EQ(c->result("sim.step", {{"sim", sims.back()}, {"dt", 200}}).at("t"), 200.0);
    const json window = c->result("sim.trajectory", {{"sim", sims.back()}, {"robot", "r9"}});
    EXPECT_EQ(window.at("robots").at(0).at("t").size(), 80u);
    EXPECT_EQ(window.at("from_t"), 1921 * 0.1);  // samples 1921 .. 2000, each at k x sample_dt
  }
  // What is left cannot take a third one: the charges are real, and given back on destroy.
  EXPECT_EQ(c->error("sim.create", {{"robots", ne_robots(10)}}).at("data"), "memory_budget_mb");
  c->result("sim.destroy", {{"sim", sims.front()}});
  EXPECT_TRUE(c->result("sim.create", {{"robots", ne_robots(10)}}).contains("sim"));
}

TEST_F(Window, APauseInterruptsALongStepWhichAnswersTheTimeItReached) {
  ServerConfig config = quiet_config();
  config.limits.max_samples = 20000;  // a small window: the hour-long step below keeps little
  start(config);
  auto c = connect();
  auto observer = connect();
  // Eight bond-graph robots sampled every millisecond: an hour of sim time takes many minutes.
  const std::string sim = sim_of(c->result("sim.create", {{"robots", bg_robots(8)}, {"sample_dt", 0.001}}));
  EXPECT_EQ(state_of(*observer, sim), "idle");
  const json step = c->request("sim.step", {{"sim", sim}, {"dt", 3600}});
  c->send_line(step.dump());
  ASSERT_TRUE(wait_for_state(*observer, sim, "stepping"));
  EXPECT_EQ(listed(*observer, sim).at("running"), false);  // "running" stays about sim.run
  const json paused = observer->result("sim.pause", {{"sim", sim}});
  const json answer = c->wait_for(step.at("id"), 60s);
  ASSERT_TRUE(answer.contains("result")) << answer.dump().substr(0, 400);
  const json& stepped = answer.at("result");
  EXPECT_EQ(stepped.at("interrupted"), true);
  const double t = stepped.at("t");
  EXPECT_GT(t, 0.0);
  EXPECT_LT(t, 3600.0);
  EXPECT_EQ(paused.at("t"), t);  // the pause is answered after the step it interrupted
  EXPECT_EQ(paused.at("running"), false);
  EXPECT_EQ(state_of(*observer, sim), "idle");
  // Interrupted at a sample boundary, with exactly the state an uninterrupted run has there.
  sim::Simulation reference(ne_config(8, 0.001, sim::ModelKind::bond_graph));
  reference.advance_to(t);
  json expected = protocol::states_result(reference.t(), reference.states());
  expected["interrupted"] = true;
  EXPECT_EQ(stepped, expected);
  // A retry is no double step: it goes on from there, and answers as a step always did.
  const json retried = c->result("sim.step", {{"sim", sim}, {"dt", 0.25}});
  reference.advance_to(t + 0.25);
  EXPECT_EQ(retried, protocol::states_result(reference.t(), reference.states()));
}

TEST_F(Window, APauseInterruptsEveryStepSentBeforeItAndNoneAfter) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", bg_robots(8)}, {"sample_dt", 0.001}}));
  // One write: two hour-long steps, a pause, a short step.
  const json first = c->request("sim.step", {{"sim", sim}, {"dt", 3600}});
  const json second = c->request("sim.step", {{"sim", sim}, {"dt", 3600}});
  const json pause = c->request("sim.pause", {{"sim", sim}});
  const json after = c->request("sim.step", {{"sim", sim}, {"dt", 0.25}});
  c->send_raw(first.dump() + "\n" + second.dump() + "\n" + pause.dump() + "\n" + after.dump() + "\n");
  const json a = c->wait_for(first.at("id"), 60s).at("result");
  const json b = c->wait_for(second.at("id"), 60s).at("result");
  const json p = c->wait_for(pause.at("id"), 60s).at("result");
  const json d = c->wait_for(after.at("id"), 60s).at("result");
  EXPECT_EQ(a.at("interrupted"), true);
  EXPECT_EQ(b.at("interrupted"), true);  // still before the pause: interrupted before its first slice
  EXPECT_EQ(b.at("t"), a.at("t"));
  EXPECT_EQ(p.at("t"), a.at("t"));
  EXPECT_FALSE(d.contains("interrupted"));
  EXPECT_NEAR(d.at("t").get<double>(), a.at("t").get<double>() + 0.25, 1e-9);  // t + dt lands on a sample
}

TEST_F(Window, ADestroyInterruptsALongStep) {
  auto c = connect();
  auto observer = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", bg_robots(8)}, {"sample_dt", 0.001}}));
  const json step = c->request("sim.step", {{"sim", sim}, {"dt", 3600}});
  c->send_line(step.dump());
  ASSERT_TRUE(wait_for_state(*observer, sim, "stepping"));
  EXPECT_EQ(observer->result("sim.destroy", {{"sim", sim}}), json::object());
  const json answer = c->wait_for(step.at("id"), 60s);
  ASSERT_TRUE(answer.contains("result")) << answer.dump().substr(0, 400);
  EXPECT_EQ(answer.at("result").at("interrupted"), true);
  EXPECT_LT(answer.at("result").at("t"), 3600.0);
  EXPECT_EQ(state_of(*observer, sim), "gone");
  EXPECT_EQ(c->error("sim.step", {{"sim", sim}, {"dt", 1}}).at("code"), -32001);
}

}  // namespace
}  // namespace twomr::server::testing
