// Durability over a real connection (docs/protocol.md "Durability"): state_hash, sim.fork now and
// in the past, sim.snapshot restored on a second server, edited and foreign snapshots refused, and
// a state directory restored (torn, corrupt and foreign logs reported, the others back).
#include "server_test_util.hpp"

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

namespace twomr::server::testing {
namespace {

// Two robots (both models, both drives), checkpoints every 0.5 s so a few seconds pass several.
json durable_create() {
  return json{{"sample_dt", 0.01},
              {"checkpoint_interval", 0.5},
              {"robots", json::array({robot("bg", "bond-graph", 0, 1, 1),
                                      json{{"id", "ne"}, {"model", "newton-euler"}, {"drive", "voltage"},
                                           {"commands", json::array({json{{"t", 0.2}, {"voltage", {3, 6, -2}}}})}}})}};
}

// The same client actions on a simulation.
void drive(TestClient& c, const std::string& sim, double first_dt) {
  c.result("sim.step", {{"sim", sim}, {"dt", first_dt}});
  c.result("sim.command", {{"sim", sim}, {"robot", "bg"}, {"torque", {0.5, -1, 0.25}}});
  c.result("sim.command", {{"sim", sim}, {"robot", "ne"}, {"voltage", {-6, 2, 2}}, {"at", 1.234}});
  c.result("sim.step", {{"sim", sim}, {"dt", 0.61}});
}

json state_of(TestClient& c, const std::string& sim) { return c.result("sim.state", {{"sim", sim}}); }
// The samples since `since`; without from_t and events_from, which differ on purpose: a fork or a
// restored snapshot holds samples and events from the checkpoint it was replayed from on, the
// original from t = 0.
json trajectory_of(TestClient& c, const std::string& sim, double since) {
  json answer = c.result("sim.trajectory", {{"sim", sim}, {"since", since}});
  answer.erase("from_t");
  answer.erase("events_from");
  return answer;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string temp_dir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/twomr_" + name + "_" + std::to_string(::getpid());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

using DurabilityTest = ServerFixture;

TEST_F(DurabilityTest, StateHashIsEqualExactlyForEqualStates) {
  auto c = connect();
  const std::string a = sim_of(c->result("sim.create", durable_create()));
  const std::string b = sim_of(c->result("sim.create", durable_create()));
  const json sa = state_of(*c, a), sb = state_of(*c, b);
  ASSERT_TRUE(sa.contains("state_hash"));
  EXPECT_EQ(sa.at("state_hash").get<std::string>().size(), 64u);
  EXPECT_EQ(sa.at("state_hash"), sb.at("state_hash"));
  drive(*c, a, 0.3);
  drive(*c, b, 0.3);
  EXPECT_EQ(state_of(*c, a).at("state_hash"), state_of(*c, b).at("state_hash"));
  c->result("sim.command", {{"sim", b}, {"robot", "bg"}, {"torque", {0, 0, 1}}, {"at", 5}});
  EXPECT_NE(state_of(*c, a).at("state_hash"), state_of(*c, b).at("state_hash"));
  // The hash of the one robot asked for is still the simulation's.
  EXPECT_EQ(c->result("sim.state", {{"sim", a}, {"robot", "ne"}}).at("state_hash"), state_of(*c, a).at("state_hash"));
}

TEST_F(DurabilityTest, ForksNowAndInThePastGoOnBitForBitAndApart) {
  auto c = connect();
  const std::string original = sim_of(c->result("sim.create", durable_create()));
  drive(*c, original, 0.73);  // t = 1.34, past checkpoints at 0.5 and 1.0
  const json now = state_of(*c, original);

  const json fork_now = c->result("sim.fork", {{"sim", original}});
  EXPECT_EQ(fork_now.at("t"), now.at("t"));
  const std::string twin = sim_of(fork_now);
  EXPECT_EQ(state_of(*c, twin).dump(), now.dump());

  // In the past: the same as a simulation given the same actions up to then.
  const json fork_past = c->result("sim.fork", {{"sim", original}, {"t", 0.9}});
  EXPECT_EQ(fork_past.at("t"), 0.9);
  const std::string past = sim_of(fork_past);
  const std::string reference = sim_of(c->result("sim.create", durable_create()));
  c->result("sim.step", {{"sim", reference}, {"dt", 0.73}});
  c->result("sim.command", {{"sim", reference}, {"robot", "bg"}, {"torque", {0.5, -1, 0.25}}});
  c->result("sim.command", {{"sim", reference}, {"robot", "ne"}, {"voltage", {-6, 2, 2}}, {"at", 1.234}});
  c->result("sim.run", {{"sim", reference}, {"until", 0.9}});
  c->notification("sim.finished");
  EXPECT_EQ(state_of(*c, past).dump(), state_of(*c, reference).dump());

  // Both forks go on like the originals would, byte for byte, states and samples.
  for (const std::string& sim : {original, twin, past, reference}) {
    c->result("sim.command", {{"sim", sim}, {"robot", "bg"}, {"torque", {-1, 0, 1}}, {"at", 1.5}});
  }
  c->result("sim.step", {{"sim", past}, {"dt", 0.44}});  // to 1.34
  c->result("sim.step", {{"sim", reference}, {"dt", 0.44}});
  for (const std::string& sim : {original, twin, past, reference}) c->result("sim.step", {{"sim", sim}, {"dt", 0.8}});
  EXPECT_EQ(state_of(*c, twin).dump(), state_of(*c, original).dump());
  EXPECT_EQ(trajectory_of(*c, twin, 1.34).dump(), trajectory_of(*c, original, 1.34).dump());
  EXPECT_EQ(state_of(*c, past).dump(), state_of(*c, reference).dump());
  EXPECT_EQ(trajectory_of(*c, past, 1.0).dump(), trajectory_of(*c, reference, 1.0).dump());

  // A command to the fork does not reach the original.
  const json before = state_of(*c, original);
  c->result("sim.command", {{"sim", twin}, {"robot", "ne"}, {"voltage", {1, 1, 1}}});
  EXPECT_EQ(state_of(*c, original).dump(), before.dump());
  EXPECT_NE(state_of(*c, twin).at("state_hash"), before.at("state_hash"));

  EXPECT_EQ(c->error("sim.fork", {{"sim", original}, {"t", 99}}).at("data"), "t");
  EXPECT_EQ(c->error("sim.fork", {{"sim", original}, {"t", -1}}).at("data"), "t");
  EXPECT_EQ(c->error("sim.fork", {{"sim", "sim-999"}}).at("code"), -32001);
}

TEST_F(DurabilityTest, ASnapshotRestoresOnASecondServerAndBothGoOnAlike) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", durable_create()));
  drive(*c, sim, 0.52);
  const json snapshot = c->result("sim.snapshot", {{"sim", sim}}).at("snapshot");
  EXPECT_EQ(snapshot.at("format"), "twomr-snapshot");
  EXPECT_EQ(snapshot.at("state_hash"), state_of(*c, sim).at("state_hash"));

  Server second(quiet_config());
  second.start();
  TestClient other(second.port());
  const json created = other.result("sim.create", {{"snapshot", snapshot}});
  const std::string copy = sim_of(created);
  EXPECT_EQ(created.at("t"), snapshot.at("t"));
  EXPECT_EQ(state_of(other, copy).dump(), state_of(*c, sim).dump());
  c->result("sim.command", {{"sim", sim}, {"robot", "ne"}, {"voltage", {2, 2, 2}}});
  other.result("sim.command", {{"sim", copy}, {"robot", "ne"}, {"voltage", {2, 2, 2}}});
  c->result("sim.step", {{"sim", sim}, {"dt", 0.77}});
  other.result("sim.step", {{"sim", copy}, {"dt", 0.77}});
  EXPECT_EQ(state_of(other, copy).dump(), state_of(*c, sim).dump());
  const double t = snapshot.at("t").get<double>();
  EXPECT_EQ(trajectory_of(other, copy, t).dump(), trajectory_of(*c, sim, t).dump());
  second.stop();
}

TEST_F(DurabilityTest, EditedAndForeignSnapshotsAreRefusedSayingSo) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", durable_create()));
  drive(*c, sim, 0.52);
  const json snapshot = c->result("sim.snapshot", {{"sim", sim}}).at("snapshot");

  json edited = snapshot;  // one state entry of the checkpoint changed
  json& x = edited["log"][1]["checkpoint"]["robots"][0]["x"][0];
  x = x.get<double>() + 1e-9;
  const json refused = c->error("sim.create", {{"snapshot", edited}});
  EXPECT_EQ(refused.at("code"), -32602);
  EXPECT_EQ(refused.at("data"), "snapshot");
  EXPECT_NE(refused.at("message").get<std::string>().find("does not reproduce"), std::string::npos)
      << refused.dump();

  json rehashed = snapshot;
  rehashed["state_hash"] = std::string(64, 'a');
  EXPECT_EQ(c->error("sim.create", {{"snapshot", rehashed}}).at("data"), "snapshot");

  json foreign = snapshot;
  foreign["log"][0]["program"] = "0.0.0-elsewhere";
  const json other_build = c->error("sim.create", {{"snapshot", foreign}});
  EXPECT_EQ(other_build.at("data"), "snapshot.log[0]");
  EXPECT_NE(other_build.at("message").get<std::string>().find("0.0.0-elsewhere"), std::string::npos);
  // Nothing was kept of the refused ones.
  EXPECT_EQ(c->result("sim.list").at("simulations").size(), 1u);
}

// The log is held against the memory budget (docs/protocol.md "Memory of the log"): commands,
// the one record that grows without bound, are refused with -32006 once the log would not fit,
// and the simulation goes on answering; a long stepping loop does not grow it (advances compact).
TEST_F(DurabilityTest, TheLogCountsInTheMemoryBudget) {
  ServerConfig config = quiet_config();
  config.limits.memory_budget_mb = 1;
  start(config);
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"sample_dt", 0.01}, {"robots", json::array({robot("r", "newton-euler", 0, 0, 0)})}}));
  for (int k = 0; k < 200; ++k) c->result("sim.step", {{"sim", sim}, {"dt", 0.01}});
  json path = json::array();
  for (int i = 0; i < 200; ++i) path.push_back({0.001 * i, 1.0});
  int accepted = 0;
  json refusal;
  for (; accepted < 1000; ++accepted) {
    const json answer = c->call("sim.command", {{"sim", sim}, {"robot", "r"}, {"waypoints", path}});
    if (answer.contains("error")) {
      refusal = answer.at("error");
      break;
    }
  }
  ASSERT_FALSE(refusal.is_null()) << "1,000 paths of 200 waypoints fit in a budget of 1 MB";
  EXPECT_EQ(refusal.at("code"), -32006) << refusal.dump();
  EXPECT_EQ(refusal.at("data"), "memory_budget_mb") << refusal.dump();
  // Each path's record is a little more than its waypoints' text, and the 200 steps left one
  // advance record: a megabyte holds fewer paths than that many texts, and more than half.
  const double path_bytes = static_cast<double>(path.dump().size());
  EXPECT_LT(accepted, 1048576 / path_bytes);
  EXPECT_GT(accepted, 0.5 * 1048576 / path_bytes);
  EXPECT_EQ(c->result("sim.state", {{"sim", sim}}).at("t"), 2.0);
}

TEST(DurabilityStateDir, RestartRestoresEverySimulationPausedUnderItsIdAndReportsBrokenLogs) {
  const std::string dir = temp_dir("state_dir");
  ServerConfig config = quiet_config();
  config.state_dir = dir;
  std::map<std::string, json> states;
  std::string torn, corrupt, foreign, destroyed;
  {
    Server server(config);
    server.start();
    TestClient c(server.port());
    for (int i = 0; i < 5; ++i) {
      const std::string sim = sim_of(c.result("sim.create", durable_create()));
      drive(c, sim, 0.3 + 0.1 * i);
      states[sim] = state_of(c, sim);
    }
    auto it = states.begin();
    torn = (it++)->first;
    corrupt = (it++)->first;
    foreign = (it++)->first;
    destroyed = it->first;
    c.result("sim.destroy", {{"sim", destroyed}});
    states.erase(destroyed);
    EXPECT_FALSE(std::filesystem::exists(dir + "/" + destroyed + ".log"));
    // A run records its progress and its end.
    c.result("sim.run", {{"sim", torn}, {"duration", 0.25}});
    c.notification("sim.finished");
    states[torn] = state_of(c, torn);
    server.stop();
  }
  // A crash mid-write, a damaged record, another build's log.
  {
    std::ofstream(dir + "/" + torn + ".log", std::ios::app) << "{\"advance\":9.5,\"t\":9.";
    std::string text = read_text(dir + "/" + corrupt + ".log");
    const auto second_line = text.find('\n') + 1;
    text = text.substr(0, second_line) + "#####" + text.substr(second_line + 5);
    write_text(dir + "/" + corrupt + ".log", text);
    std::string other = read_text(dir + "/" + foreign + ".log");
    const auto at = other.find("\"program\":\"") + 11;
    other = other.substr(0, at) + "9" + other.substr(at);
    write_text(dir + "/" + foreign + ".log", other);
  }
  Server server(config);
  server.start();
  TestClient c(server.port());
  std::string report;
  for (const std::string& line : server.restore_report()) report += line + "\n";
  EXPECT_NE(report.find(torn + ".log:"), std::string::npos) << report;
  EXPECT_NE(report.find("torn"), std::string::npos) << report;
  EXPECT_NE(report.find(corrupt + ".log:2: not restored"), std::string::npos) << report;
  EXPECT_NE(report.find(foreign + ".log:1: not restored"), std::string::npos) << report;
  const json list = c.result("sim.list").at("simulations");
  std::set<std::string> listed;
  for (const json& s : list) {
    listed.insert(s.at("sim").get<std::string>());
    EXPECT_FALSE(s.at("running").get<bool>());
  }
  states.erase(corrupt);
  states.erase(foreign);
  for (const auto& [sim, state] : states) {
    EXPECT_TRUE(listed.count(sim)) << sim << "\n" << report;
    EXPECT_EQ(state_of(c, sim).dump(), state.dump()) << sim;
  }
  EXPECT_EQ(listed.size(), states.size());
  // New simulations never take a name a log holds.
  const std::string fresh = sim_of(c.result("sim.create", durable_create()));
  EXPECT_EQ(fresh, "sim-6");
  // A restored simulation goes on and is saved as before.
  c.result("sim.step", {{"sim", torn}, {"dt", 0.1}});
  server.stop();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace twomr::server::testing
