// Many clients at once, long work next to short work, and clients that vanish.
#include "server_test_util.hpp"

#include <atomic>
#include <vector>

#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server::testing {
namespace {

class Concurrency : public ServerFixture {};

json scenario_for(int i, const std::string& model) {
  return json{{"name", "client-" + std::to_string(i)},
              {"duration", 0.6},
              {"sample_dt", 0.01},
              {"robots",
               {json{{"id", "r" + std::to_string(i)},
                     {"model", model},
                     {"pose", {0.1 * i, -0.05 * i, 0.01 * i}},
                     {"commands",
                      {json{{"t", 0}, {"torque", {0.05 * i, 1.0 - 0.1 * i, 0.5}}},
                       json{{"t", 0.25}, {"torque", {-0.3, 0.2 * (i % 4), 0.0}}}}}}}}};
}

// Each client drives its own simulation its own way (steps of different sizes at sample
// boundaries, or a run); all must get exactly what the scenario gives when run alone.
TEST_F(Concurrency, SixteenClientsGetExactlyTheTrajectoriesTheirScenariosGiveAlone) {
  constexpr int kClients = 16;
  for (const std::string model : {"newton-euler", "bond-graph"}) {
    std::vector<json> trajectories(kClients), states(kClients);
    std::vector<std::string> failures(kClients);
    std::vector<std::thread> threads;
    for (int i = 0; i < kClients; ++i) {
      threads.emplace_back([&, i] {
        try {
          TestClient c(port);
          json scenario = scenario_for(i, model);
          json create = scenario;
          create.erase("duration");
          const std::string sim = sim_of(c.result("sim.create", create));
          if (i % 4 == 3) {
            c.result("sim.run", {{"sim", sim}, {"duration", 0.6}});
            c.notification("sim.finished");
          } else {
            const int pieces = 1 + i % 6;  // 0.6 s in 1..6 steps, all on sample boundaries
            for (int k = 0; k < pieces; ++k) {
              c.result("sim.step", {{"sim", sim}, {"dt", 0.6 / pieces}});
              c.result("sim.state", {{"sim", sim}});  // interleaved queries change nothing
            }
          }
          trajectories[i] = c.result("sim.trajectory", {{"sim", sim}});
          states[i] = c.result("sim.state", {{"sim", sim}});
          c.result("sim.destroy", {{"sim", sim}});
        } catch (const std::exception& e) {
          failures[i] = e.what();
        }
      });
    }
    for (auto& t : threads) t.join();
    for (int i = 0; i < kClients; ++i) {
      ASSERT_TRUE(failures[i].empty()) << "client " << i << ": " << failures[i];
      const sim::ScenarioResult alone = sim::run_scenario(sim::parse_scenario(scenario_for(i, model)));
      ASSERT_EQ(trajectories[i].at("robots").size(), 1u);
      EXPECT_EQ(trajectories[i].at("robots")[0], protocol::to_json(alone.trajectories[0])) << model << " client " << i;
      EXPECT_EQ(states[i].at("robots")[0], protocol::to_json(alone.final_states[0])) << model << " client " << i;
      EXPECT_DOUBLE_EQ(states[i].at("t").get<double>(), 0.6);
    }
  }
}

// Sim time of the bond-graph robot that one worker integrates in about `wall_s` of wall time.
double sim_seconds_for(TestClient& c, double wall_s) {
  const std::string sim = sim_of(c.result("sim.create", {{"robots", {robot("cal", "bond-graph", 0.3, 1, -0.7)}}}));
  const auto t0 = std::chrono::steady_clock::now();
  c.result("sim.step", {{"sim", sim}, {"dt", 2.0}});
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c.result("sim.destroy", {{"sim", sim}});
  return std::min(3000.0, 2.0 * wall_s / std::max(took, 1e-3));
}

TEST_F(Concurrency, LongStepsDelayNeitherOtherSimulationsNorServerInfo) {
  auto control = connect();
  const double long_dt = sim_seconds_for(*control, 1.5);
  // Two long steps: as many as there are workers.
  std::vector<std::unique_ptr<TestClient>> busy;
  std::vector<json> requests;
  for (int i = 0; i < 2; ++i) {
    busy.push_back(connect());
    const std::string sim = sim_of(busy.back()->result("sim.create", {{"robots", {robot("b", "bond-graph", 0.3, 1, -0.7)}}}));
    requests.push_back(busy.back()->request("sim.step", {{"sim", sim}, {"dt", long_dt}}));
    busy.back()->send_line(requests.back().dump());
  }
  const auto started = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(100ms);

  auto t0 = std::chrono::steady_clock::now();
  control->result("server.info");
  const double info_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(info_s, 0.25);  // milliseconds when idle; generous for a loaded machine

  t0 = std::chrono::steady_clock::now();
  const std::string quick = sim_of(control->result("sim.create", {{"robots", {robot("q", "bond-graph", 0, 1, 1)}}}));
  const json stepped = control->result("sim.step", {{"sim", quick}, {"dt", 0.1}});
  const double quick_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_DOUBLE_EQ(stepped.at("t").get<double>(), 0.1);
  EXPECT_LT(quick_s, 1.0);
  // sim.list answers at once too, and sees the long steps part way.
  const json list = control->result("sim.list");
  EXPECT_EQ(list.at("simulations").size(), 3u);

  for (std::size_t i = 0; i < busy.size(); ++i) {
    const json r = busy[i]->wait_for(requests[i].at("id"), 60s);
    EXPECT_TRUE(r.contains("result")) << r.dump();
  }
  const double long_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_GT(long_s, 2 * (quick_s + info_s));  // the short work did not wait for the long
}

TEST_F(Concurrency, RequestsOnOneSimulationApplyInArrivalOrder) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  // Pipelined without waiting: step, command, step, state: each sees the one before.
  std::vector<json> ids;
  for (int k = 0; k < 20; ++k) {
    json r = c->request("sim.step", {{"sim", sim}, {"dt", 0.01}});
    ids.push_back(r.at("id"));
    c->send_line(r.dump());
  }
  for (int k = 0; k < 20; ++k) {
    const json r = c->wait_for(ids[k]);
    EXPECT_NEAR(r.at("result").at("t").get<double>(), 0.01 * (k + 1), 1e-12);
  }
}

TEST_F(Concurrency, AClientVanishingMidRunHarmsNobody) {
  auto observer = connect();
  std::string sim;
  {
    TestClient starter(port);
    sim = sim_of(starter.result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
    starter.result("sim.subscribe", {{"sim", sim}, {"every", 0.01}});
    starter.result("sim.run", {{"sim", sim}});
  }  // closed mid-run, with a subscription
  std::this_thread::sleep_for(100ms);
  const double t1 = observer->result("sim.state", {{"sim", sim}}).at("t");
  std::this_thread::sleep_for(100ms);
  const json list = observer->result("sim.list");
  EXPECT_EQ(list.at("simulations")[0].at("running"), true);  // the run outlives its starter
  EXPECT_GT(list.at("simulations")[0].at("t").get<double>(), t1);
  EXPECT_EQ(observer->result("sim.pause", {{"sim", sim}}).at("running"), false);
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (server->stats().connections > 1 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(server->stats().connections, 1u);
  EXPECT_EQ(server->stats().queued_messages, 0u);
}

TEST_F(Concurrency, AClientVanishingMidLargeResponseHarmsNobody) {
  auto observer = connect();
  const std::string sim = sim_of(observer->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  observer->result("sim.step", {{"sim", sim}, {"dt", 200.0}});  // 20001 samples: a few MB of trajectory
  for (int i = 0; i < 10; ++i) {
    TestClient greedy(port, 4096);
    for (int k = 0; k < 3; ++k) greedy.send_line(greedy.request("sim.trajectory", {{"sim", sim}}).dump());
    if (i % 2) greedy.read_line(50ms);  // some read a little, then all vanish
  }
  const json tr = observer->result("sim.trajectory", {{"sim", sim}, {"stride", 1000}});
  EXPECT_EQ(tr.at("robots")[0].at("t").size(), 21u);
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (server->stats().connections > 1 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(server->stats().connections, 1u);
  EXPECT_EQ(server->stats().queued_bytes, 0u);
}

TEST_F(Concurrency, ASimulationOutlivesTheConnectionThatCreatedIt) {
  std::string sim;
  {
    TestClient creator(port);
    sim = sim_of(creator.result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  }
  auto other = connect();
  EXPECT_DOUBLE_EQ(other->result("sim.step", {{"sim", sim}, {"dt", 0.1}}).at("t").get<double>(), 0.1);
}

}  // namespace
}  // namespace twomr::server::testing
