// Limits sized to the machine: the default robot limit takes ordinary swarms, a server-wide memory
// budget protects memory and names its flag, and a failed creation gives back what it reserved.
// Also the pieces they rest on: the manual clock, the one exception-to-error mapping, the
// notification's params offset, and the refusal of an open port without a token.
#include "server_test_util.hpp"

#include <boost/asio/io_context.hpp>

#include "twomr/core/errors.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/protocol/errors.hpp"
#include "twomr/server/rpc_errors.hpp"
#include "twomr/protocol/jsonrpc.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/server/clock.hpp"
#include "twomr/server/config.hpp"

namespace twomr::server::testing {
namespace {

json newton_euler_robots(int n) {
  json robots = json::array();
  for (int k = 0; k < n; ++k) {
    std::string id = std::to_string(k);
    id.insert(0, 1, 'r');  // not "r" + ...: GCC 12 warns (-Wrestrict) about that, wrongly
    robots.push_back(json{{"id", id}, {"model", "newton-euler"}});
  }
  return robots;
}

class Limits : public ServerFixture {};

TEST_F(Limits, TheDefaultsTakeAThousandRobotSimulationAndATenThousandRobotScenario) {
  auto c = connect();
  EXPECT_GE(c->result("server.info").at("limits").at("max_robots").get<std::size_t>(), 10000u);
  const json created = c->result("sim.create", {{"robots", newton_euler_robots(1000)}});
  EXPECT_EQ(created.at("robots").size(), 1000u);
  EXPECT_EQ(c->result("sim.step", {{"sim", sim_of(created)}, {"dt", 0.02}}).at("robots").size(), 1000u);
  // Building ten thousand robots takes a while on a loaded machine under the sanitizers.
  const json answer = c->call(
      "scenario.run", {{"scenario", {{"duration", 0.02}, {"robots", newton_euler_robots(10000)}}}, {"trajectory", false}},
      100s);
  ASSERT_TRUE(answer.contains("result")) << answer.dump().substr(0, 400);
  const json& scenario = answer.at("result");
  ASSERT_EQ(scenario.at("robots").size(), 10000u);
  EXPECT_DOUBLE_EQ(scenario.at("t").get<double>(), 0.02);
}

TEST_F(Limits, AFailedCreationGivesItsPlaceBack) {
  ServerConfig config = quiet_config();
  config.limits.max_simulations = 1;
  start(config);
  auto c = connect();
  // Parsed, then refused while the simulation is built (the registry place is held by then).
  const json bad = json::array({json{{"id", "r"}, {"model", "newton-euler"}, {"params", {{"m", -1}}}}});
  for (int k = 0; k < 3; ++k) {
    const json e = c->error("sim.create", {{"robots", bad}});
    EXPECT_EQ(e.at("code"), -32602);
    EXPECT_EQ(e.at("data"), "robots[0].params.m");
  }
  // A kept scenario whose run fails gives its place back too.
  const json failing = {{"duration", 1.0}, {"robots", {robot("r", "bond-graph", 1, 1, 1)}}, {"solver", {{"max_num_steps", 3}}}};
  EXPECT_EQ(c->error("scenario.run", {{"scenario", failing}, {"keep", true}}).at("code"), -32003);
  EXPECT_EQ(c->result("server.info").at("simulations"), 0);
  // The one place is free: a simulation takes it, and then there is none.
  const std::string sim = sim_of(c->result("sim.create", {{"robots", newton_euler_robots(1)}}));
  EXPECT_EQ(c->error("sim.create", {{"robots", newton_euler_robots(1)}}).at("data"), "max_simulations");
  c->result("sim.destroy", {{"sim", sim}});
  EXPECT_TRUE(c->result("sim.create", {{"robots", newton_euler_robots(1)}}).contains("sim"));
}

TEST_F(Limits, TheMemoryBudgetRefusesCreationAndAdvancesPastItAndNamesItsFlag) {
  ServerConfig config = quiet_config();
  config.limits.memory_budget_mb = 1;
  config.limits.max_simulations = 2;
  start(config);
  auto c = connect();
  auto expect_budget_error = [](const json& e) {
    EXPECT_EQ(e.at("code"), -32006) << e.dump();
    EXPECT_EQ(e.at("data"), "memory_budget_mb") << e.dump();
    const std::string message = e.at("message");
    EXPECT_NE(message.find("memory budget of 1 MB"), std::string::npos) << message;
    EXPECT_NE(message.find("--memory-budget-mb"), std::string::npos) << message;
  };
  // 100 robots' models alone are over 1 MB; the refusal costs no place in the registry.
  expect_budget_error(c->error("sim.create", {{"robots", newton_euler_robots(100)}}));
  expect_budget_error(c->error("scenario.run", {{"scenario", {{"duration", 0.1}, {"robots", newton_euler_robots(100)}}}}));

  const json ten = newton_euler_robots(10);
  const std::string sim = sim_of(c->result("sim.create", {{"robots", ten}, {"sample_dt", 0.1}}));
  // 2,001 samples of 10 robots would be kept: over the budget, so time does not move.
  expect_budget_error(c->error("sim.step", {{"sim", sim}, {"dt", 200}}));
  expect_budget_error(c->error("sim.run", {{"sim", sim}, {"duration", 200}}));
  EXPECT_EQ(c->result("sim.state", {{"sim", sim}}).at("t"), 0.0);
  // A run without an end stops at the last sample the budget holds.
  c->result("sim.run", {{"sim", sim}});
  const json finished = c->notification("sim.finished");
  EXPECT_EQ(finished.at("params").at("reason"), "error");
  expect_budget_error(finished.at("params").at("error"));
  const double t_stopped = finished.at("params").at("t");
  EXPECT_GT(t_stopped, 10.0);
  EXPECT_LT(t_stopped, 200.0);
  // The budget is spent: another simulation does not fit; destroying the first gives it back.
  expect_budget_error(c->error("sim.create", {{"robots", ten}}));
  c->result("sim.destroy", {{"sim", sim}});
  EXPECT_TRUE(c->result("sim.create", {{"robots", ten}}).contains("sim"));
}

TEST(CommandLine, NewFlagsAndTheirHelp) {
  const auto d = parse_command_line({});
  EXPECT_EQ(d.config.limits.max_robots, 16384u);
  EXPECT_FALSE(d.config.insecure);
  EXPECT_EQ(d.config.limits.memory_budget_mb, default_memory_budget_mb());
  EXPECT_GE(default_memory_budget_mb(), 64u);
  const auto c = parse_command_line({"--memory-budget-mb", "123", "--insecure", "--max-robots=200"});
  EXPECT_EQ(c.config.limits.memory_budget_mb, 123u);
  EXPECT_TRUE(c.config.insecure);
  EXPECT_EQ(c.config.limits.max_robots, 200u);
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--memory-budget-mb", "0"},
                                             {"--memory-budget-mb", "lots"}, {"--insecure=yes"}}) {
    EXPECT_THROW(parse_command_line(bad), std::invalid_argument) << bad[0];
  }
  const std::string help = usage();
  EXPECT_NE(help.find("--memory-budget-mb N"), std::string::npos);
  EXPECT_NE(help.find("--insecure"), std::string::npos);
  EXPECT_NE(help.find("(default 16384)"), std::string::npos);
}

TEST(Exposure, BeyondLoopbackNeedsATokenOrInsecure) {
  ServerConfig config = quiet_config();
  for (const char* address : {"127.0.0.1", "127.0.0.2", "::1", "::ffff:127.0.0.1"}) {
    config.bind = address;
    EXPECT_NO_THROW(check_exposure(config)) << address;
  }
  for (const char* address : {"0.0.0.0", "::", "192.168.1.20", "::ffff:10.0.0.1"}) {
    config.bind = address;
    try {
      check_exposure(config);
      ADD_FAILURE() << address << " should be refused";
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("--token-file FILE"), std::string::npos) << message;
      EXPECT_NE(message.find("--insecure"), std::string::npos) << message;
    }
    ServerConfig with_token = config;
    with_token.token = "t";
    EXPECT_NO_THROW(check_exposure(with_token)) << address;
    ServerConfig insecure = config;
    insecure.insecure = true;
    EXPECT_NO_THROW(check_exposure(insecure)) << address;
  }
  // The library refuses too, before it listens.
  config.bind = "0.0.0.0";
  Server server(config);
  EXPECT_THROW(server.start(), std::invalid_argument);
}

TEST(ManualClockTest, TimersFireOnlyWhenTheClockReachesThemOnTheirExecutor) {
  boost::asio::io_context io;
  ManualClock clock;
  const auto t0 = clock.now();
  auto first = clock.make_timer(io.get_executor());
  auto second = clock.make_timer(io.get_executor());
  std::vector<int> fired;
  first->wait_until(t0 + 10ms, [&] { fired.push_back(1); });
  second->wait_until(t0 + 5ms, [&] { fired.push_back(2); });
  EXPECT_EQ(clock.pending(), 2u);
  EXPECT_TRUE(clock.wait_for_pending(2, 0ms));
  clock.advance(4ms);
  io.run();
  io.restart();
  EXPECT_TRUE(fired.empty());
  clock.advance(6ms);  // both due: earliest first, and only when their executor runs them
  EXPECT_TRUE(fired.empty());
  io.run();
  io.restart();
  EXPECT_EQ(fired, (std::vector<int>{2, 1}));
  EXPECT_EQ(clock.now() - t0, 10ms);
  EXPECT_EQ(clock.pending(), 0u);
  EXPECT_FALSE(clock.wait_for_pending(1, 0ms));

  // Cancelled and replaced waits never run; a wait already due runs at once.
  first->wait_until(clock.now() + 1ms, [&] { fired.push_back(3); });
  first->cancel();
  second->wait_until(clock.now() + 1ms, [&] { fired.push_back(4); });
  second->wait_until(clock.now() + 2ms, [&] { fired.push_back(5); });
  EXPECT_EQ(clock.pending(), 1u);
  clock.advance(2ms);
  first->wait_until(clock.now(), [&] { fired.push_back(6); });
  io.run();
  EXPECT_EQ(fired, (std::vector<int>{2, 1, 5, 6}));
}

TEST(ErrorMapping, EveryKindOfExceptionHasOneAnswer) {
  using protocol::ErrorCode;
  using protocol::RpcError;
  auto map = [](auto exception, server::ErrorContext context = {}) {
    return server::to_rpc_error(std::make_exception_ptr(exception), context);
  };
  const RpcError passed = map(RpcError(ErrorCode::busy, "busy", "sim"));
  EXPECT_EQ(passed.code(), ErrorCode::busy);
  EXPECT_EQ(passed.data(), "sim");

  const RpcError input = map(sim::InputError("robots[2].params.m", "m must be > 0"));
  EXPECT_EQ(input.code(), ErrorCode::invalid_params);
  EXPECT_STREQ(input.what(), "m must be > 0");
  EXPECT_EQ(input.data(), "robots[2].params.m");
  EXPECT_EQ(map(sim::InputError("", "bad time"), {.input_field = "at", .t_s = std::nullopt}).data(), "at");
  EXPECT_EQ(map(sim::InputError("", "bad time")).data(), "");

  const RpcError robot = map(sim::UnknownRobot("r9"));
  EXPECT_EQ(robot.code(), ErrorCode::unknown_robot);
  EXPECT_STREQ(robot.what(), "unknown robot 'r9'");
  EXPECT_EQ(robot.data(), "robot");
  const RpcError listed = map(sim::UnknownRobot("alpah", {"beta", "alpha"}));
  EXPECT_EQ(listed.code(), ErrorCode::unknown_robot);
  EXPECT_STREQ(listed.what(), "unknown robot 'alpah' (did you mean 'alpha'? valid: alpha, beta)");
  EXPECT_EQ(listed.data(), "robot");

  const RpcError solver = map(sim::SolverError("CVODE gave up", 0.25, -1));
  EXPECT_EQ(solver.code(), ErrorCode::solver_failure);
  EXPECT_STREQ(solver.what(), "CVODE gave up");
  EXPECT_EQ(solver.data(), json({{"t", 0.25}}));
  EXPECT_EQ(map(sim::SolverError("CVODE gave up", 0.25, -1), {.input_field = "", .t_s = 0.2}).data(), json({{"t", 0.2}}));

  const RpcError width = map(render::InvalidRequest("width", "too narrow"));
  EXPECT_EQ(width.code(), ErrorCode::invalid_params);
  EXPECT_EQ(width.data(), "width");
  const RpcError large = map(render::LimitExceeded("height", "too tall"));
  EXPECT_EQ(large.code(), ErrorCode::limit_exceeded);
  EXPECT_EQ(large.data(), "max_image_px");
  const RpcError who = map(render::UnknownRobot("robots[1]", "no such robot"));
  EXPECT_EQ(who.code(), ErrorCode::unknown_robot);
  EXPECT_EQ(who.data(), "robots[1]");
  const RpcError backend = map(render::BackendError("osmesa", "no context"));
  EXPECT_EQ(backend.code(), ErrorCode::internal_error);
  EXPECT_STREQ(backend.what(), "rendering failed: no context");
  EXPECT_EQ(backend.data(), "osmesa");

  const RpcError other = map(std::runtime_error("disk on fire"));
  EXPECT_EQ(other.code(), ErrorCode::internal_error);
  EXPECT_STREQ(other.what(), "disk on fire");
  EXPECT_TRUE(other.data().is_null());
  const RpcError odd = map(42);
  EXPECT_EQ(odd.code(), ErrorCode::internal_error);
}

TEST(NotificationText, TellsWhereParamsBegins) {
  for (const std::string method : {"sim.state", "m\"\\\n\xc3\xa9"}) {
    std::size_t params_at = 0;
    const std::string line = protocol::serialize_notification_text(method, R"({"t":1})", params_at);
    EXPECT_EQ(line, protocol::serialize_notification_text(method, R"({"t":1})"));
    EXPECT_EQ(line.substr(params_at), R"({"t":1}})") << method;
  }
}

}  // namespace
}  // namespace twomr::server::testing
