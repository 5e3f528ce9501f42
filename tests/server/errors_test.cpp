// Every error code of docs/protocol.md "Errors", on a connection that survives all of them.
#include "server_test_util.hpp"

#include <algorithm>
#include <cstdio>

namespace twomr::server::testing {
namespace {

class Errors : public ServerFixture {
 protected:
  // After any bad input the same connection still answers.
  static void expect_alive(TestClient& c) { EXPECT_EQ(c.result("server.info").at("protocol"), 1); }
};

json raw_answer(TestClient& c, const std::string& line) {
  c.send_line(line);
  return c.read();
}

TEST_F(Errors, InvalidJsonAndNonFiniteLiteralsAreParseErrors) {
  auto c = connect();
  const std::vector<std::string> lines = {"{", "not json",
                                          R"({"jsonrpc":"2.0","id":1,"method":"sim.step","params":{"dt":NaN}})",
                                          R"({"jsonrpc":"2.0","id":1,"method":"sim.step","params":{"dt":Infinity}})",
                                          "{\"a\":\"\xc3\x28\"}",  // invalid UTF-8
                                          std::string("\x00\x01\x02", 3)};
  for (const std::string& line : lines) {
    const json a = raw_answer(*c, line);
    EXPECT_EQ(a.at("error").at("code"), -32700) << line;
    EXPECT_TRUE(a.at("id").is_null());
  }
  expect_alive(*c);
}

TEST_F(Errors, NumberBeyondDoubleRangeNamesTheField) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  const json a = raw_answer(*c, R"({"jsonrpc":"2.0","id":7,"method":"sim.step","params":{"sim":")" + sim + R"(","dt":1e400}})");
  EXPECT_EQ(a.at("id"), 7);
  EXPECT_EQ(a.at("error").at("code"), -32602);
  EXPECT_EQ(a.at("error").at("data"), "dt");
  const json b = raw_answer(*c, R"({"jsonrpc":"2.0","id":8,"method":"sim.command","params":{"sim":")" + sim +
                                    R"(","robot":"r","torque":[0,-1e999,0]}})");
  EXPECT_EQ(b.at("error").at("data"), "torque[1]");
  expect_alive(*c);
}

TEST_F(Errors, OversizeLineThenAValidRequestOnTheSameConnection) {
  ServerConfig config = quiet_config();
  config.limits.max_message_bytes = 1024;
  start(config);
  auto c = connect();
  c->send_raw(std::string(R"({"jsonrpc":"2.0","id":1,"method":"sim.list","params":{"pad":")") + std::string(5000, 'x') +
              "\"}}\n");
  const json a = c->read();
  EXPECT_EQ(a.at("error").at("code"), -32600);
  EXPECT_EQ(a.at("error").at("data"), "max_message_bytes");
  EXPECT_TRUE(a.at("id").is_null());
  EXPECT_EQ(c->result("sim.list").at("simulations"), json::array());
  // The limit is announced.
  EXPECT_EQ(c->result("server.info").at("limits").at("max_message_bytes"), 1024);
}

TEST_F(Errors, OversizeLineAtTheDefaultLimit) {
  auto c = connect();
  std::string big(9u << 20, ' ');
  c->send_raw(big);  // no newline yet: the server says so before the line ends, and holds nothing
  const json a = c->read();
  EXPECT_EQ(a.at("error").at("code"), -32600);
  c->send_raw(big + "\n");
  expect_alive(*c);
}

TEST_F(Errors, InvalidRequests) {
  auto c = connect();
  for (const std::string line : {"5", "\"server.info\"", "null", "[]", R"({"id":1,"method":"server.info"})",
                                 R"({"jsonrpc":"1.0","id":1,"method":"server.info"})",
                                 R"({"jsonrpc":"2.0","id":1,"method":42})",
                                 R"({"jsonrpc":"2.0","id":[1],"method":"server.info"})",
                                 R"({"jsonrpc":"2.0","id":1,"method":"server.info","params":"x"})"}) {
    const json a = raw_answer(*c, line);
    ASSERT_TRUE(a.is_object()) << line << " -> " << a.dump();
    EXPECT_EQ(a.at("error").at("code"), -32600) << line;
  }
  expect_alive(*c);
}

TEST_F(Errors, UnknownMethod) {
  auto c = connect();
  const json e = c->error("sim.explode");
  EXPECT_EQ(e.at("code"), -32601);
  EXPECT_EQ(e.at("data"), "method");
  // sim.render exists only in builds with the renderer; either way the answer is an error code.
  const json methods = c->result("server.info").at("methods");
  const bool has_render = std::find(methods.begin(), methods.end(), "sim.render") != methods.end();
  EXPECT_EQ(c->error("sim.render", {{"sim", "x"}}).at("code"), has_render ? -32001 : -32601);
  expect_alive(*c);
}

TEST_F(Errors, InvalidParamsNameTheField) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  struct Case {
    std::string method;
    json params;
    std::string field;
  };
  const Case cases[] = {
      {"sim.step", {{"sim", sim}, {"dt", 0}}, "dt"},
      {"sim.step", {{"sim", sim}, {"dt", -0.5}}, "dt"},
      {"sim.step", {{"sim", sim}, {"dt", "1"}}, "dt"},
      {"sim.step", {{"sim", sim}}, "dt"},
      {"sim.step", {{"dt", 1}}, "sim"},
      {"sim.step", {{"sim", 5}, {"dt", 1}}, "sim"},
      {"sim.step", {{"sim", sim}, {"dt", 1}, {"extra", 1}}, "extra"},
      {"sim.step", json::array({sim, 1}), "params"},
      {"sim.run", {{"sim", sim}, {"rate", -1}}, "rate"},
      {"sim.run", {{"sim", sim}, {"duration", 0}}, "duration"},
      {"sim.run", {{"sim", sim}, {"duration", 1}, {"until", 2}}, "until"},
      {"sim.subscribe", {{"sim", sim}, {"every", 0}}, "every"},
      {"sim.command", {{"sim", sim}, {"robot", "r"}, {"torque", {1, 2}}}, "torque"},
      {"sim.command", {{"sim", sim}, {"robot", "r"}, {"voltage", {1, 2, 3}}}, "voltage"},  // torque drive
      {"sim.command", {{"sim", sim}, {"robot", "r"}}, "torque"},
      {"sim.trajectory", {{"sim", sim}, {"stride", 0}}, "stride"},
      {"sim.create", {{"robots", {json{{"id", "r"}, {"params", {{"m", -1}}}}}}}, "robots[0].params.m"},
      {"sim.create", {{"robots", {json{{"id", "r"}, {"params", {{"mass", 1}}}}}}}, "robots[0].params.mass"},
      {"sim.create", {{"robots", {json{{"id", "r"}}, json{{"id", "r"}}}}}, "robots[1].id"},
      {"sim.create", {{"robots", {json{{"id", "r"}, {"drive", "steam"}}}}}, "robots[0].drive"},
      {"sim.create", {{"robots", json::array()}}, "robots"},
      {"sim.create", {{"robots", {json{{"id", "r"}}}}, {"sample_dt", -1}}, "sample_dt"},
      {"scenario.run", {{"scenario", {{"robots", {json{{"id", "r"}}}}}}}, "scenario.duration"},
      {"auth", {{"token", 5}}, "token"},
      {"server.info", {{"verbose", true}}, "verbose"},
  };
  for (const auto& k : cases) {
    const json e = c->error(k.method, k.params);
    EXPECT_EQ(e.at("code"), -32602) << k.method << " " << k.params.dump() << " -> " << e.dump();
    EXPECT_EQ(e.at("data"), k.field) << k.method << " " << k.params.dump() << " -> " << e.dump();
  }
  // A command before the simulation's time.
  c->result("sim.step", {{"sim", sim}, {"dt", 0.2}});
  EXPECT_EQ(c->error("sim.command", {{"sim", sim}, {"robot", "r"}, {"torque", {0, 0, 0}}, {"at", 0.1}}).at("data"), "at");
  expect_alive(*c);
}

TEST_F(Errors, UnknownSimulationAndRobot) {
  auto c = connect();
  for (const std::string method : {"sim.step", "sim.state", "sim.destroy", "sim.pause", "sim.run", "sim.trajectory",
                                   "sim.subscribe", "sim.command"}) {
    json params{{"sim", "sim-none"}, {"robot", "r"}, {"torque", {0, 0, 0}}};
    if (method == "sim.destroy" || method == "sim.pause" || method == "sim.run") params = {{"sim", "sim-none"}};
    if (method == "sim.state" || method == "sim.trajectory") params = {{"sim", "sim-none"}};
    if (method == "sim.step") params = {{"sim", "sim-none"}, {"dt", 1}};
    if (method == "sim.subscribe") params = {{"sim", "sim-none"}, {"every", 1}};
    const json e = c->error(method, params);
    EXPECT_EQ(e.at("code"), -32001) << method << " " << e.dump();
    EXPECT_EQ(e.at("data"), "sim") << method;
  }
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  for (const auto& [method, params] :
       std::vector<std::pair<std::string, json>>{{"sim.state", {{"sim", sim}, {"robot", "ghost"}}},
                                                 {"sim.trajectory", {{"sim", sim}, {"robot", "ghost"}}},
                                                 {"sim.command", {{"sim", sim}, {"robot", "ghost"}, {"torque", {0, 0, 0}}}}}) {
    const json e = c->error(method, params);
    EXPECT_EQ(e.at("code"), -32002) << method;
    EXPECT_EQ(e.at("data"), "robot") << method;
    // The message says which robots there are.
    EXPECT_EQ(e.at("message"), "unknown robot 'ghost' (valid: r)") << method;
  }
  expect_alive(*c);
}

TEST_F(Errors, StepWhileRunningIsBusy) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  const json e = c->error("sim.step", {{"sim", sim}, {"dt", 0.1}});
  EXPECT_EQ(e.at("code"), -32005);
  EXPECT_EQ(c->error("sim.run", {{"sim", sim}}).at("code"), -32005);
  // Queries and commands still work while it runs.
  EXPECT_TRUE(c->result("sim.state", {{"sim", sim}}).contains("robots"));
  const json cmd = c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"torque", {0, 0, 0}}});
  EXPECT_GE(cmd.at("t").get<double>(), 0.0);
  c->result("sim.pause", {{"sim", sim}});
  EXPECT_TRUE(c->result("sim.step", {{"sim", sim}, {"dt", 0.1}}).contains("robots"));
}

TEST_F(Errors, SolverFailureLeavesTheSimulationUsable) {
  auto c = connect();
  // CVODE may take only a few internal steps per sample: spinning the wheels up needs more.
  const std::string sim = sim_of(c->result(
      "sim.create", {{"robots", {robot("r", "bond-graph", 1, 1, 1)}}, {"solver", {{"max_num_steps", 3}}}}));
  const json e = c->error("sim.step", {{"sim", sim}, {"dt", 1.0}});
  ASSERT_EQ(e.at("code"), -32003) << e.dump();
  const double t_failed = e.at("data").at("t").get<double>();
  EXPECT_LT(t_failed, 1.0);
  const json state = c->result("sim.state", {{"sim", sim}});
  EXPECT_EQ(state.at("t").get<double>(), t_failed);
  const json tr = c->result("sim.trajectory", {{"sim", sim}}).at("robots").at(0);
  EXPECT_EQ(tr.at("t").back().get<double>(), t_failed);
  // A run that fails ends with reason "error".
  c->result("sim.run", {{"sim", sim}});
  const json finished = c->notification("sim.finished");
  EXPECT_EQ(finished.at("params").at("reason"), "error");
  EXPECT_EQ(finished.at("params").at("error").at("code"), -32003);
  expect_alive(*c);
}

TEST_F(Errors, LimitsExceeded) {
  ServerConfig config = quiet_config();
  config.limits.max_simulations = 2;
  config.limits.max_robots = 2;
  config.limits.max_step_s = 5;
  config.max_subscriptions = 2;
  config.limits.max_samples = 1000;
  start(config);
  auto c = connect();
  const json one = json::array({json{{"id", "r"}, {"model", "newton-euler"}}});
  const std::string sim = sim_of(c->result("sim.create", {{"robots", one}}));
  c->result("sim.create", {{"robots", one}});
  json e = c->error("sim.create", {{"robots", one}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_simulations");
  e = c->error("scenario.run", {{"scenario", {{"duration", 0.1}, {"robots", one}}}, {"keep", true}});
  EXPECT_EQ(e.at("data"), "max_simulations");
  // A scenario that is not kept needs no slot.
  EXPECT_TRUE(c->result("scenario.run", {{"scenario", {{"duration", 0.1}, {"robots", one}}}}).contains("robots"));

  json three = json::array();
  for (const char* id : {"a", "b", "c"}) three.push_back(json{{"id", id}, {"model", "newton-euler"}});
  c->result("sim.destroy", {{"sim", sim}});
  e = c->error("sim.create", {{"robots", three}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_robots");

  const std::string other = sim_of(c->result("sim.create", {{"robots", one}}));
  e = c->error("sim.step", {{"sim", other}, {"dt", 6}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_step_s");
  e = c->error("scenario.run", {{"scenario", {{"duration", 6}, {"robots", one}}}});
  EXPECT_EQ(e.at("data"), "max_step_s");

  c->result("sim.subscribe", {{"sim", other}, {"every", 1}});
  const std::string second = c->result("sim.subscribe", {{"sim", other}, {"every", 1}}).at("subscription");
  e = c->error("sim.subscribe", {{"sim", other}, {"every", 1}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_subscriptions");
  c->result("sim.unsubscribe", {{"subscription", second}});
  EXPECT_TRUE(c->result("sim.subscribe", {{"sim", other}, {"every", 1}}).contains("subscription"));
  // Subscriptions are per connection.
  auto d = connect();
  EXPECT_TRUE(d->result("sim.subscribe", {{"sim", other}, {"every", 1}}).contains("subscription"));

  // Samples: 4 s at 1 ms records 4001 > 1000. A simulation keeps the latest 1000 (window_test.cpp
  // has runs without an end), a scenario.run must answer with all of them.
  c->result("sim.destroy", {{"sim", other}});
  const std::string fine = sim_of(c->result("sim.create", {{"robots", one}, {"sample_dt", 0.001}}));
  EXPECT_EQ(c->result("sim.step", {{"sim", fine}, {"dt", 4}}).at("t"), 4.0);
  EXPECT_EQ(c->result("sim.trajectory", {{"sim", fine}}).at("robots").at(0).at("t").size(), 1000u);
  e = c->error("scenario.run", {{"scenario", {{"duration", 4}, {"sample_dt", 0.001}, {"robots", one}}}});
  EXPECT_EQ(e.at("code"), -32006);
  EXPECT_EQ(e.at("data"), "max_samples");
  EXPECT_EQ(c->error("scenario.run", {{"scenario", {{"duration", 4}, {"sample_dt", 0.001}, {"robots", one}}},
                                      {"trajectory", false}, {"render", json::object()}})
                .at("data"),
            "max_samples");
  // Kept and not answered with, its samples need not all fit: it keeps its window.
  c->result("sim.destroy", {{"sim", fine}});
  const json kept = c->result("scenario.run", {{"scenario", {{"duration", 4}, {"sample_dt", 0.001}, {"robots", one}}},
                                               {"trajectory", false}, {"keep", true}});
  EXPECT_EQ(c->result("sim.trajectory", {{"sim", kept.at("sim")}}).at("from_t"), 3001 * 0.001);
  EXPECT_EQ(c->result("server.info").at("limits").at("max_samples"), 1000);
  EXPECT_GT(c->result("server.info").at("limits").at("memory_budget_mb"), 0);
  expect_alive(*c);
}

TEST_F(Errors, ConnectionLimit) {
  ServerConfig config = quiet_config();
  config.limits.max_connections = 2;
  start(config);
  auto a = connect();
  auto b = connect();
  a->result("server.info");
  b->result("server.info");
  TestClient refused(port);
  const json e = refused.read();
  EXPECT_EQ(e.at("error").at("code"), -32006);
  EXPECT_EQ(e.at("error").at("data"), "max_connections");
  EXPECT_TRUE(refused.closed_by_server());
  a->close();
  // The slot comes back once the server has seen the close.
  const auto deadline = std::chrono::steady_clock::now() + 5s;
  while (server->stats().connections > 1 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
  auto c = connect();
  EXPECT_EQ(c->result("server.info").at("protocol"), 1);
}

class Auth : public ServerFixture {
 protected:
  void SetUp() override {
    ServerConfig config = quiet_config();
    config.token = "s3cret-token";
    start(config);
  }
};

TEST_F(Auth, CallsBeforeAuthAreUnauthorized) {
  auto c = connect();
  for (const std::string method : {"server.info", "sim.list", "sim.create", "no.such.method"}) {
    const json e = c->error(method);
    EXPECT_EQ(e.at("code"), -32004) << method;
  }
  EXPECT_EQ(c->error("auth", {{"token", "wrong"}}).at("code"), -32004);
  EXPECT_EQ(c->error("auth", {{"token", "s3cret-token "}}).at("code"), -32004);
  EXPECT_EQ(c->error("server.info").at("code"), -32004);
  EXPECT_EQ(c->result("auth", {{"token", "s3cret-token"}}), json::object());
  EXPECT_EQ(c->result("server.info").at("protocol"), 1);
  // Authentication belongs to the connection.
  auto other = connect();
  EXPECT_EQ(other->error("sim.list").at("code"), -32004);
  // In a batch, auth first lets the rest through.
  other->send_line(R"([{"jsonrpc":"2.0","id":1,"method":"auth","params":{"token":"s3cret-token"}},)"
                   R"({"jsonrpc":"2.0","id":2,"method":"sim.list"}])");
  const json batch = other->read();
  ASSERT_EQ(batch.size(), 2u);
  for (const auto& m : batch) EXPECT_TRUE(m.contains("result")) << m.dump();
}

TEST(TokenFile, FirstLineStripped) {
  const std::string path = ::testing::TempDir() + "/twomr_token.txt";
  {
    std::ofstream out(path);
    out << "  \tabc-123 \r\nsecond line\n";
  }
  EXPECT_EQ(read_token_file(path), "abc-123");
  {
    std::ofstream out(path);
    out << "   \n";
  }
  EXPECT_THROW(read_token_file(path), std::runtime_error);
  std::remove(path.c_str());
  EXPECT_THROW(read_token_file(path), std::runtime_error);
}

TEST(CommandLine, FlagsAndDefaults) {
  const auto d = parse_command_line({});
  EXPECT_EQ(d.config.bind, "127.0.0.1");
  EXPECT_EQ(d.config.port, 7878);
  EXPECT_EQ(d.config.limits.max_message_bytes, 8u << 20);
  const auto c = parse_command_line({"--bind", "0.0.0.0", "--port=0", "--threads", "3", "--max-message-bytes", "4096",
                                     "--max-simulations", "5", "--max-robots", "6", "--max-step-s", "7.5",
                                     "--max-image-px", "512", "--max-connections", "9", "--max-samples", "5000"});
  EXPECT_EQ(c.config.bind, "0.0.0.0");
  EXPECT_EQ(c.config.port, 0);
  EXPECT_EQ(c.config.threads, 3u);
  EXPECT_EQ(c.config.limits.max_message_bytes, 4096u);
  EXPECT_EQ(c.config.limits.max_simulations, 5u);
  EXPECT_EQ(c.config.limits.max_robots, 6u);
  EXPECT_EQ(c.config.limits.max_step_s, 7.5);
  EXPECT_EQ(c.config.limits.max_image_px, 512);
  EXPECT_EQ(c.config.limits.max_connections, 9u);
  EXPECT_EQ(c.config.limits.max_samples, 5000u);
  EXPECT_TRUE(parse_command_line({"--help"}).help);
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--port", "70000"}, {"--port", "-1"}, {"--threads"},
                                             {"--max-step-s", "0"}, {"--max-step-s", "nan"}, {"--frobnicate"},
                                             {"--threads", "2x"}}) {
    EXPECT_THROW(parse_command_line(bad), std::invalid_argument) << bad[0];
  }
}

}  // namespace
}  // namespace twomr::server::testing
