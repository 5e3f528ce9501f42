// RpcConnection against the real twomr-server (TWOMR_SERVER_PATH, set by CMake): answers are
// matched by id with notifications skipped, errors keep code/message/data, an id-null error is
// the answer to the one outstanding request, and a refused connection names the endpoint.

#include "twomr/clients/rpc_connection.hpp"

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

extern char** environ;

namespace twomr::clients {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

// The server child process: started with --port 0, stopped (SIGTERM, reaped) by the destructor.
class ServerProcess {
 public:
  ServerProcess() {
    int pipe_fds[2];
    if (::pipe(pipe_fds) != 0) throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipe_fds[0]);
    posix_spawn_file_actions_addclose(&actions, pipe_fds[1]);
    std::string path = TWOMR_SERVER_PATH;
    std::string port_flag = "--port", port_value = "0";
    char* argv[] = {path.data(), port_flag.data(), port_value.data(), nullptr};
    const int status = ::posix_spawn(&pid_, path.c_str(), &actions, nullptr, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipe_fds[1]);
    stdout_ = SocketHandle(pipe_fds[0]);  // any descriptor: the handle only closes it
    if (status != 0) throw std::runtime_error("cannot start " + path);
    port_ = ReadReadyPort();
  }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;
  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  std::uint16_t port() const { return port_; }

 private:
  std::uint16_t ReadReadyPort() {
    const std::regex ready(R"(twomr-server listening on .+:(\d+))");
    std::string seen;
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd entry{stdout_.get(), POLLIN, 0};
      if (::poll(&entry, 1, 200) <= 0) continue;
      char chunk[4096];
      const ssize_t got = ::read(stdout_.get(), chunk, sizeof chunk);
      if (got <= 0) break;
      seen.append(chunk, static_cast<std::size_t>(got));
      std::smatch match;
      if (std::regex_search(seen, match, ready))
        return static_cast<std::uint16_t>(std::stoi(match[1]));
    }
    throw std::runtime_error("twomr-server printed no ready line; stdout: " + seen);
  }

  pid_t pid_ = -1;
  SocketHandle stdout_;
  std::uint16_t port_ = 0;
};

class RpcConnectionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = new ServerProcess(); }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }
  static RpcConnection Connect() { return RpcConnection("127.0.0.1", server_->port(), 30s); }
  static ServerProcess* server_;
};
ServerProcess* RpcConnectionTest::server_ = nullptr;

TEST_F(RpcConnectionTest, CallReturnsTheResult) {
  RpcConnection connection = Connect();
  EXPECT_EQ(connection.Call("server.info", std::nullopt).at("protocol"), 1);
  EXPECT_EQ(connection.Call("server.info", json::object()).at("protocol"), 1);
  EXPECT_EQ(connection.skipped_messages(), 0u);
}

TEST_F(RpcConnectionTest, NotificationsAreSkippedWhileWaiting) {
  RpcConnection connection = Connect();
  const std::string sim = connection.Call("sim.create", json{{"robots", {{{"id", "r1"}}}}})
                              .at("sim")
                              .get<std::string>();
  connection.Call("sim.subscribe", json{{"sim", sim}, {"every", 0.1}});
  const json stepped = connection.Call("sim.step", json{{"sim", sim}, {"dt", 0.5}});
  EXPECT_NEAR(stepped.at("t").get<double>(), 0.5, 1e-12);
  // The five sim.state notifications (0.1 ... 0.5) were sent before the next answer.
  EXPECT_EQ(connection.Call("sim.state", json{{"sim", sim}}).at("t"), stepped.at("t"));
  EXPECT_EQ(connection.skipped_messages(), 5u);
  EXPECT_EQ(connection.Call("sim.destroy", json{{"sim", sim}}), json::object());
}

TEST_F(RpcConnectionTest, ErrorsKeepCodeMessageAndData) {
  RpcConnection connection = Connect();
  try {
    connection.Call("sim.step", json{{"sim", "no-such-sim"}, {"dt", -1.0}});
    FAIL() << "sim.step with dt -1 succeeded";
  } catch (const RpcError& error) {
    EXPECT_EQ(error.code(), -32602);
    EXPECT_FALSE(error.rpc_message().empty());
    EXPECT_NE(error.data().dump().find("dt"), std::string::npos) << error.data().dump();
    EXPECT_EQ(error.ToJson().at("code"), -32602);
  }
  try {
    connection.Call("no.such.method", std::nullopt);
    FAIL() << "an unknown method succeeded";
  } catch (const RpcError& error) {
    EXPECT_EQ(error.code(), -32601);
  }
  EXPECT_EQ(connection.Call("server.info", std::nullopt).at("protocol"), 1);
}

TEST_F(RpcConnectionTest, OversizedRequestGetsItsIdNullError) {
  RpcConnection connection = Connect();
  const json limits = connection.Call("server.info", std::nullopt).at("limits");
  const std::size_t limit = limits.value("max_message_bytes", std::size_t{8} << 20);
  try {
    connection.Call("server.info", json{{"padding", std::string(limit + 1, 'x')}});
    FAIL() << "a line over max_message_bytes was accepted";
  } catch (const RpcError& error) {
    EXPECT_EQ(error.code(), -32600);
  }
  EXPECT_EQ(connection.Call("server.info", std::nullopt).at("protocol"), 1);
}

TEST(RpcConnection, RefusedConnectionNamesTheEndpoint) {
  std::uint16_t port = 0;
  {
    ServerProcess server;  // a port that was just free, and is free again once it stops
    port = server.port();
  }
  try {
    RpcConnection connection("127.0.0.1", port, 5s);
    FAIL() << "connected to a stopped server";
  } catch (const TransportError& error) {
    EXPECT_NE(std::string(error.what()).find("127.0.0.1:" + std::to_string(port)),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace twomr::clients
