// Every method of docs/protocol.md "Methods" over a real connection, with the shape of its result.
#include "server_test_util.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "twomr/protocol/shapes.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::server::testing {
namespace {

class Methods : public ServerFixture {};

TEST_F(Methods, ServerInfo) {
  auto c = connect();
  const json info = c->result("server.info");
  EXPECT_EQ(info.at("name"), "twomr-server");
  EXPECT_TRUE(info.at("version").is_string());
  EXPECT_EQ(info.at("protocol"), 1);
  EXPECT_GE(info.at("uptime_s").get<double>(), 0.0);
  EXPECT_EQ(info.at("simulations"), 0);
  EXPECT_EQ(info.at("robots"), 0);
  EXPECT_EQ(info.at("threads"), 2);
  const json& limits = info.at("limits");
  EXPECT_EQ(limits.at("max_message_bytes"), 8u << 20);
  for (const char* key : {"max_simulations", "max_robots", "max_step_s", "max_image_px", "max_connections"}) {
    EXPECT_TRUE(limits.at(key).is_number()) << key;
  }
  c->result("sim.create", {{"robots", {robot("a", "newton-euler", 0, 0, 0), robot("b", "newton-euler", 0, 0, 0)}}});
  const json after = c->result("server.info");
  EXPECT_EQ(after.at("simulations"), 1);
  EXPECT_EQ(after.at("robots"), 2);
}

TEST_F(Methods, ModelPresetsAndDescribe) {
  auto c = connect();
  const json presets = c->result("model.presets");
  EXPECT_EQ(presets.at("presets").at("paper").at("m"), 9.5);
  EXPECT_EQ(presets.at("presets").at("paper").at("kt"), 0.04);

  const json torque = c->result("model.describe");
  EXPECT_EQ(torque.at("format"), "twomr-bond-graph");
  EXPECT_FALSE(torque.at("elements").empty());
  EXPECT_FALSE(torque.at("bonds").empty());
  const json voltage = c->result("model.describe", {{"drive", "voltage"}});
  // Voltage drive adds the armature circuits: more elements than torque drive.
  EXPECT_GT(voltage.at("elements").size(), torque.at("elements").size());
  EXPECT_EQ(c->error("model.describe", {{"preset", "moon"}}).at("data"), "preset");
}

TEST_F(Methods, CreateListCommandStepStateTrajectoryDestroy) {
  auto c = connect();
  const json created = c->result(
      "sim.create", {{"name", "demo"}, {"sample_dt", 0.01}, {"robots", {json{{"id", "r1"}, {"model", "newton-euler"}}}}});
  const std::string sim = sim_of(created);
  EXPECT_EQ(created.at("t"), 0.0);
  EXPECT_EQ(created.at("robots"), json::array({"r1"}));

  const json list = c->result("sim.list");
  ASSERT_EQ(list.at("simulations").size(), 1u);
  const json& entry = list.at("simulations")[0];
  EXPECT_EQ(entry.at("sim"), sim);
  EXPECT_EQ(entry.at("name"), "demo");
  EXPECT_EQ(entry.at("t"), 0.0);
  EXPECT_EQ(entry.at("robots"), json::array({"r1"}));
  EXPECT_EQ(entry.at("running"), false);

  EXPECT_EQ(c->result("sim.command", {{"sim", sim}, {"robot", "r1"}, {"torque", {0.0, 1.0, -1.0}}}).at("t"), 0.0);
  EXPECT_EQ(c->result("sim.command", {{"sim", sim}, {"robot", "r1"}, {"torque", {0.0, 0.0, 0.0}}, {"at", 0.3}}).at("t"),
            0.3);

  const json stepped = c->result("sim.step", {{"sim", sim}, {"dt", 0.5}});
  EXPECT_DOUBLE_EQ(stepped.at("t").get<double>(), 0.5);
  ASSERT_EQ(stepped.at("robots").size(), 1u);
  const json& state = stepped.at("robots")[0];
  EXPECT_EQ(state.at("id"), "r1");
  for (const char* key : {"t", "pose", "velocity", "wheel_speed", "current", "slip", "energy"}) {
    EXPECT_TRUE(state.contains(key)) << key;
  }
  // Straight line (docs/model.md "Experiments"): wheels 2 and 3 at +1/-1 move the robot along body -y.
  EXPECT_LT(state.at("pose")[1].get<double>(), -0.01);
  EXPECT_NEAR(state.at("pose")[2].get<double>(), 0.0, 1e-9);

  // A step that ends between samples ends exactly at t + dt.
  const json off = c->result("sim.step", {{"sim", sim}, {"dt", 0.005}});
  EXPECT_DOUBLE_EQ(off.at("t").get<double>(), 0.505);

  const json states = c->result("sim.state", {{"sim", sim}});
  EXPECT_EQ(states.at("t"), off.at("t"));
  EXPECT_EQ(states.at("robots"), off.at("robots"));
  EXPECT_EQ(c->result("sim.state", {{"sim", sim}, {"robot", "r1"}}).at("robots").size(), 1u);

  const json trajectories = c->result("sim.trajectory", {{"sim", sim}});
  const json& tr = trajectories.at("robots").at(0);
  EXPECT_EQ(tr.at("id"), "r1");
  ASSERT_EQ(tr.at("t").size(), 51u);  // 0, 0.01, ..., 0.50 (0.505 is not a sample)
  EXPECT_DOUBLE_EQ(tr.at("t")[50].get<double>(), 0.5);
  for (const char* key : {"x", "y", "theta", "vx", "vy", "omega"}) EXPECT_EQ(tr.at(key).size(), 51u) << key;
  EXPECT_EQ(tr.at("wheel_speed").size(), 3u);
  const json strided =
      c->result("sim.trajectory", {{"sim", sim}, {"robot", "r1"}, {"since", 0.1}, {"stride", 10}}).at("robots").at(0);
  ASSERT_EQ(strided.at("t").size(), 5u);  // 0.1, 0.2, 0.3, 0.4, 0.5
  EXPECT_DOUBLE_EQ(strided.at("t")[0].get<double>(), 0.1);
  EXPECT_EQ(strided.at("x")[1], tr.at("x")[20]);

  EXPECT_EQ(c->result("sim.destroy", {{"sim", sim}}), json::object());
  EXPECT_EQ(c->error("sim.state", {{"sim", sim}}).at("code"), -32001);
  EXPECT_TRUE(c->result("sim.list").at("simulations").empty());
}

TEST_F(Methods, RunPauseAndFinished) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  const json started = c->result("sim.run", {{"sim", sim}, {"duration", 0.3}});
  EXPECT_EQ(started.at("t"), 0.0);
  EXPECT_EQ(started.at("running"), true);
  const json done = c->notification("sim.finished");
  EXPECT_EQ(done.at("params").at("sim"), sim);
  EXPECT_EQ(done.at("params").at("reason"), "done");
  EXPECT_DOUBLE_EQ(done.at("params").at("t").get<double>(), 0.3);

  const json until = c->result("sim.run", {{"sim", sim}, {"until", 0.45}});
  EXPECT_EQ(until.at("running"), true);
  EXPECT_DOUBLE_EQ(c->notification("sim.finished").at("params").at("t").get<double>(), 0.45);

  // Open-ended and paced: pause ends it, the starter hears "paused".
  EXPECT_EQ(c->result("sim.run", {{"sim", sim}, {"rate", 1}}).at("running"), true);
  std::this_thread::sleep_for(100ms);
  const json paused = c->result("sim.pause", {{"sim", sim}});
  EXPECT_EQ(paused.at("running"), false);
  EXPECT_GT(paused.at("t").get<double>(), 0.45);
  const json finished = c->notification("sim.finished");
  EXPECT_EQ(finished.at("params").at("reason"), "paused");
  EXPECT_EQ(finished.at("params").at("t"), paused.at("t"));
  // Pausing a simulation that is not running is harmless and sends nothing.
  EXPECT_EQ(c->result("sim.pause", {{"sim", sim}}).at("t"), paused.at("t"));
}

TEST_F(Methods, DestroyWhileRunningTellsTheStarter) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  auto other = connect();
  EXPECT_EQ(other->result("sim.destroy", {{"sim", sim}}), json::object());
  EXPECT_EQ(c->notification("sim.finished").at("params").at("reason"), "destroyed");
}

TEST_F(Methods, SubscribeAndUnsubscribe) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  const json sub = c->result("sim.subscribe", {{"sim", sim}, {"every", 0.1}});
  const std::string id = sub.at("subscription");
  c->result("sim.step", {{"sim", sim}, {"dt", 0.35}});
  // Notifications of a step come before its answer.
  ASSERT_EQ(c->notifications.size(), 3u);
  for (int k = 0; k < 3; ++k) {
    const json& p = c->notifications[k].at("params");
    EXPECT_EQ(c->notifications[k].at("method"), "sim.state");
    EXPECT_EQ(p.at("sim"), sim);
    EXPECT_EQ(p.at("subscription"), id);
    EXPECT_NEAR(p.at("t").get<double>(), 0.1 * (k + 1), 1e-12);
    EXPECT_EQ(p.at("robots").size(), 1u);
    EXPECT_FALSE(p.contains("dropped"));
  }
  c->notifications.clear();
  EXPECT_EQ(c->result("sim.unsubscribe", {{"subscription", id}}), json::object());
  c->result("sim.step", {{"sim", sim}, {"dt", 0.3}});
  EXPECT_TRUE(c->notifications.empty());
  EXPECT_EQ(c->error("sim.unsubscribe", {{"subscription", id}}).at("data"), "subscription");
}

// sim.state, sim.step and state notifications are written as text without a json tree; each
// line must be exactly what dumping its parsed value gives (sorted keys, nlohmann's numbers and
// escapes), for every kind of request id and for robot ids that need escaping.
TEST_F(Methods, StateAnswersAreTheBytesDumpingTheirJsonGives) {
  auto c = connect();
  const std::string sim = sim_of(c->result(
      "sim.create",
      {{"robots", {robot("q\"1\\", "newton-euler", 0, 1, 1), robot("caf\xc3\xa9\x01/", "newton-euler", 0, 1, -1)}}}));
  c->result("sim.subscribe", {{"sim", sim}, {"every", 0.1}});
  const json sim_id = sim;
  std::vector<std::string> requests = {
      R"({"jsonrpc":"2.0","id":5,"method":"sim.step","params":{"sim":)" + sim_id.dump() + R"(,"dt":0.25}})"};
  for (const std::string id : {"-3", "2.5", "null", "18446744073709551615", "\"s\\\"\\u00e9\\u0001\"", "1e2"}) {
    requests.push_back(R"({"jsonrpc":"2.0","id":)" + id + R"(,"method":"sim.state","params":{"sim":)" +
                       sim_id.dump() + "}}");
  }
  requests.push_back(R"({"jsonrpc":"2.0","id":9,"method":"sim.state","params":{"sim":)" + sim_id.dump() +
                     R"(,"robot":"q\"1\\"}})");
  for (const auto& r : requests) c->send_line(r);
  std::size_t answers = 0, notes = 0;
  while (answers < requests.size()) {
    const auto line = c->read_line();
    ASSERT_TRUE(line) << "answers so far " << answers;
    const json message = json::parse(*line);
    const auto dump = [](const json& value) { return value.dump(-1, ' ', false, json::error_handler_t::replace); };
    if (message.contains("id")) {
      ++answers;
      ASSERT_TRUE(message.contains("result")) << *line;
      // The envelope is written in this order on purpose; only its result is a sorted dump.
      EXPECT_EQ(*line, R"({"jsonrpc":"2.0","id":)" + dump(message.at("id")) + R"(,"result":)" +
                           dump(message.at("result")) + "}");
      EXPECT_EQ(message.at("result").at("robots").size(), message.at("id") == 9 ? 1u : 2u) << *line;
    } else {
      ++notes;
      EXPECT_EQ(*line, R"({"jsonrpc":"2.0","method":"sim.state","params":)" + dump(message.at("params")) + "}");
      EXPECT_EQ(message.at("method"), "sim.state");
      EXPECT_EQ(message.at("params").at("robots").size(), 2u);
    }
  }
  EXPECT_EQ(notes, 2u);
}

TEST_F(Methods, AuthWithoutATokenIsAccepted) {
  auto c = connect();
  EXPECT_EQ(c->result("auth", {{"token", "anything"}}), json::object());
}

// scenario.run gives exactly what running the scenario alone in this process gives.
TEST_F(Methods, ScenarioRunMatchesTheScenarioRunAlone) {
  for (const std::string model : {"newton-euler", "bond-graph"}) {
    const json scenario{{"name", "circle"},
                        {"duration", 0.4},
                        {"sample_dt", 0.01},
                        {"robots", {robot("a", model, 0, 1, 1), robot("b", model, 0.2, -0.5, 0.1)}}};
    auto c = connect();
    const json result = c->result("scenario.run", {{"scenario", scenario}});
    EXPECT_FALSE(result.contains("sim"));
    EXPECT_DOUBLE_EQ(result.at("t").get<double>(), 0.4);

    const sim::ScenarioResult alone = sim::run_scenario(sim::parse_scenario(scenario));
    // The same shape as twomr-sim's output, name included.
    EXPECT_EQ(result, protocol::to_json(alone, true)) << model;
    EXPECT_EQ(result.at("name"), "circle");
    ASSERT_EQ(result.at("robots").size(), 2u);
    for (std::size_t i = 0; i < 2; ++i) {
      EXPECT_EQ(result.at("robots")[i], protocol::to_json(alone.final_states[i])) << model;
      EXPECT_EQ(result.at("trajectories")[i], protocol::to_json(alone.trajectories[i])) << model;
    }

    const json no_trajectory = c->result("scenario.run", {{"scenario", scenario}, {"trajectory", false}});
    EXPECT_FALSE(no_trajectory.contains("trajectories"));
    EXPECT_EQ(no_trajectory.at("robots"), result.at("robots"));

    const json kept = c->result("scenario.run", {{"scenario", scenario}, {"keep", true}});
    const std::string sim = kept.at("sim");
    const json state = c->result("sim.state", {{"sim", sim}});
    EXPECT_EQ(state.at("robots"), result.at("robots"));
    // The kept simulation goes on from where the scenario ended.
    EXPECT_DOUBLE_EQ(c->result("sim.step", {{"sim", sim}, {"dt", 0.1}}).at("t").get<double>(), 0.5);
    c->result("sim.destroy", {{"sim", sim}});
  }
}

// A run split into sim.step calls at sample boundaries, a sim.run, and one long step agree bit
// for bit (docs/protocol.md "Independence and determinism").
TEST_F(Methods, SplittingARunDoesNotChangeIt) {
  auto c = connect();
  const json robots = {robot("r", "bond-graph", 0.1, 1, 0.5)};
  const std::string whole = sim_of(c->result("sim.create", {{"robots", robots}}));
  const std::string split = sim_of(c->result("sim.create", {{"robots", robots}}));
  const std::string ran = sim_of(c->result("sim.create", {{"robots", robots}}));
  c->result("sim.step", {{"sim", whole}, {"dt", 0.6}});
  for (int i = 0; i < 6; ++i) c->result("sim.step", {{"sim", split}, {"dt", 0.1}});
  c->result("sim.run", {{"sim", ran}, {"duration", 0.6}});
  c->notification("sim.finished");
  const json a = c->result("sim.trajectory", {{"sim", whole}});
  EXPECT_EQ(a, c->result("sim.trajectory", {{"sim", split}}));
  EXPECT_EQ(a, c->result("sim.trajectory", {{"sim", ran}}));
  EXPECT_EQ(c->result("sim.state", {{"sim", whole}}), c->result("sim.state", {{"sim", ran}}));
}

// Long steps and runs advance several samples per Simulation call (as many as fit in a quarter
// of a work slice); a subscription makes them go sample by sample. Neither changes a number: 10 s
// of three robots with command changes agree bit for bit whether taken in one sim.step, in a
// sim.run, in 0.05 s steps, or in one sim.step with a subscription open.
TEST_F(Methods, PiecesOfSeveralSamplesChangeNoNumber) {
  auto c = connect();
  json robots = json::array();
  for (int i = 0; i < 3; ++i) {
    const double sign = i % 2 == 0 ? 1.0 : -1.0;
    std::string id = "r";
    id += std::to_string(i);
    robots.push_back({{"id", id},
                      {"model", i == 2 ? "newton-euler" : "bond-graph"},
                      {"pose", {0.5 * i, 0.0, 0.1 * i}},
                      {"commands", json::array({json{{"t", 0}, {"torque", {0.2 * i, sign, 0.5}}},
                                                json{{"t", 2.5}, {"torque", {-0.3, 0.4 * sign, 1.0}}},
                                                json{{"t", 6.125}, {"torque", {0.0, 0.0, 0.0}}}})}});
  }
  std::vector<std::string> sims;
  for (int k = 0; k < 4; ++k) sims.push_back(sim_of(c->result("sim.create", {{"robots", robots}})));
  c->result("sim.step", {{"sim", sims[0]}, {"dt", 10}});
  c->result("sim.run", {{"sim", sims[1]}, {"duration", 10}});
  c->notification("sim.finished");
  for (int k = 0; k < 200; ++k) c->result("sim.step", {{"sim", sims[2]}, {"dt", 0.05}});
  auto watcher = connect();
  watcher->result("sim.subscribe", {{"sim", sims[3]}, {"every", 0.5}});
  c->result("sim.step", {{"sim", sims[3]}, {"dt", 10}});
  for (int k = 1; k <= 20; ++k) {
    const json m = watcher->notification("sim.state");
    EXPECT_NEAR(m.at("params").at("t").get<double>(), 0.5 * k, 1e-9) << "every 0.5 s, none skipped";
  }
  const json trajectory = c->result("sim.trajectory", {{"sim", sims[0]}});
  const json state = c->result("sim.state", {{"sim", sims[0]}});
  EXPECT_EQ(state.at("t"), 10.0);
  for (int k = 1; k < 4; ++k) {
    EXPECT_EQ(c->result("sim.trajectory", {{"sim", sims[k]}}), trajectory) << "simulation " << k;
    EXPECT_EQ(c->result("sim.state", {{"sim", sims[k]}}), state) << "simulation " << k;
  }
}

TEST_F(Methods, BatchesAndNotifications) {
  auto c = connect();
  c->send_line(R"([{"jsonrpc":"2.0","id":"a","method":"server.info"},{"jsonrpc":"2.0","method":"sim.list"},)"
               R"({"jsonrpc":"2.0","id":"b","method":"no.such"},5])");
  const json batch = c->read();
  ASSERT_TRUE(batch.is_array());
  ASSERT_EQ(batch.size(), 3u);  // the notification gets no answer
  std::map<std::string, json> by_id;
  for (const auto& m : batch) by_id[m.at("id").dump()] = m;
  EXPECT_TRUE(by_id.at("\"a\"").contains("result"));
  EXPECT_EQ(by_id.at("\"b\"").at("error").at("code"), -32601);
  EXPECT_EQ(by_id.at("null").at("error").at("code"), -32600);

  // Only notifications (even failing ones): nothing comes back; the next answer is the next request's.
  c->send_line(R"([{"jsonrpc":"2.0","method":"sim.list"},{"jsonrpc":"2.0","method":"sim.step","params":{}}])");
  c->send_line(R"({"jsonrpc":"2.0","method":"no.such"})");
  c->send_line(R"({"jsonrpc":"2.0","id":99,"method":"sim.list"})");
  EXPECT_EQ(c->read().at("id"), 99);
}

}  // namespace
}  // namespace twomr::server::testing
