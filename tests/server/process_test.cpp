// twomr-server as a process: the ready line, logging, token files, clean exit on SIGINT/SIGTERM.
#include "server_test_util.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>

#include <cstdio>
#include <regex>
#include <sstream>

namespace twomr::server::testing {
namespace {

class ServerProcess {
 public:
  explicit ServerProcess(std::vector<std::string> args) {
    stderr_path_ = ::testing::TempDir() + "/twomr_server_stderr_" + std::to_string(::getpid()) + "_" +
                   std::to_string(counter_++) + ".log";
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      const int err = ::open(stderr_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
      ::dup2(err, STDERR_FILENO);
      ::close(out[0]);
      std::vector<char*> argv;
      std::string exe = TWOMR_SERVER_EXE;
      argv.push_back(exe.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(exe.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    stdout_fd_ = out[0];
  }
  ~ServerProcess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (stdout_fd_ >= 0) ::close(stdout_fd_);
    std::remove(stderr_path_.c_str());
  }

  // The first stdout line, within the timeout.
  std::string first_line(std::chrono::milliseconds timeout = 10s) {
    std::string line;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{stdout_fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char c;
      if (::read(stdout_fd_, &c, 1) != 1) break;
      if (c == '\n') return line;
      line += c;
    }
    return line;
  }

  // Exit status after the signal, or -1 if it did not exit within the timeout.
  int signal_and_wait(int signal_number, std::chrono::milliseconds timeout = 15s) {
    ::kill(pid_, signal_number);
    return wait(timeout);
  }
  int wait(std::chrono::milliseconds timeout = 15s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }
  std::string stderr_text() const {
    std::ifstream in(stderr_path_);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  static inline int counter_ = 0;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  bool exited_ = false;
  std::string stderr_path_;
};

std::uint16_t port_of(const std::string& ready_line) {
  std::smatch m;
  static const std::regex pattern(R"(^twomr-server listening on 127\.0\.0\.1:(\d+)$)");
  if (!std::regex_match(ready_line, m, pattern)) throw std::runtime_error("bad ready line: " + ready_line);
  return static_cast<std::uint16_t>(std::stoi(m[1]));
}

TEST(Process, PrintsTheReadyLineServesAndStopsCleanlyOnSigterm) {
  ServerProcess process({"--port", "0", "--threads", "2"});
  const std::uint16_t port = port_of(process.first_line());
  ASSERT_NE(port, 0);
  {
    TestClient c(port);
    EXPECT_EQ(c.result("server.info").at("threads"), 2);
    const std::string sim = sim_of(c.result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
    c.result("sim.run", {{"sim", sim}});  // still running when the signal comes
    EXPECT_EQ(c.error("sim.step", {{"sim", "nope"}, {"dt", 1}}).at("code"), -32001);
    // Client text in the log cannot forge a line.
    EXPECT_EQ(c.error("evil\ntwomr-server: forged").at("code"), -32601);
    // Answer what is in flight, then close: the starter hears its run end, then EOF.
    EXPECT_EQ(process.signal_and_wait(SIGTERM), 0);
    EXPECT_EQ(c.notification("sim.finished").at("params").at("reason"), "paused");
    EXPECT_TRUE(c.closed_by_server());
  }
  const std::string log = process.stderr_text();
  EXPECT_NE(log.find("conn 1 open from 127.0.0.1:"), std::string::npos) << log;
  EXPECT_NE(log.find("conn 1 closed"), std::string::npos) << log;
  EXPECT_NE(log.find("-32001"), std::string::npos) << log;  // errors are logged
  EXPECT_EQ(log.find("\ntwomr-server: forged"), std::string::npos) << log;
  EXPECT_NE(log.find("evil?twomr-server: forged"), std::string::npos) << log;
}

TEST(Process, TokenFileAndSigint) {
  const std::string token_path = ::testing::TempDir() + "/twomr_process_token.txt";
  {
    std::ofstream out(token_path);
    out << "  correct-horse-battery \n";
  }
  ServerProcess process({"--port", "0", "--token-file", token_path});
  const std::uint16_t port = port_of(process.first_line());
  {
    TestClient c(port);
    EXPECT_EQ(c.error("server.info").at("code"), -32004);
    EXPECT_EQ(c.error("auth", {{"token", "guess"}}).at("code"), -32004);
    EXPECT_EQ(c.result("auth", {{"token", "correct-horse-battery"}}), json::object());
    EXPECT_EQ(c.result("server.info").at("protocol"), 1);
  }
  EXPECT_EQ(process.signal_and_wait(SIGINT), 0);
  const std::string log = process.stderr_text();
  EXPECT_EQ(log.find("correct-horse-battery"), std::string::npos) << "the token must never be logged";
  EXPECT_EQ(log.find("guess"), std::string::npos);
  std::remove(token_path.c_str());
}

TEST(Process, BadCommandLinesExitWithStatusTwo) {
  ServerProcess unknown({"--frobnicate"});
  EXPECT_EQ(unknown.wait(), 2);
  ServerProcess no_token({"--token-file", "/nonexistent/twomr-token"});
  EXPECT_EQ(no_token.wait(), 2);
}

TEST(Process, ANonLoopbackBindWithoutATokenIsRefusedUnlessInsecure) {
  ServerProcess open({"--bind", "0.0.0.0", "--port", "0"});
  EXPECT_EQ(open.wait(), 2);
  EXPECT_EQ(open.first_line(100ms), "") << "it must not have listened";
  const std::string why = open.stderr_text();
  EXPECT_NE(why.find("--token-file FILE"), std::string::npos) << why;
  EXPECT_NE(why.find("--insecure"), std::string::npos) << why;

  ServerProcess insecure({"--bind", "0.0.0.0", "--port", "0", "--insecure"});
  std::smatch m;
  const std::string ready = insecure.first_line();
  ASSERT_TRUE(std::regex_match(ready, m, std::regex(R"(^twomr-server listening on 0\.0\.0\.0:(\d+)$)"))) << ready;
  {
    TestClient c(static_cast<std::uint16_t>(std::stoi(m[1])));
    EXPECT_EQ(c.result("server.info").at("protocol"), 1);
  }
  EXPECT_EQ(insecure.signal_and_wait(SIGTERM), 0);
}

TEST(Process, AnInFlightStepIsAnsweredBeforeTheServerExits) {
  ServerProcess process({"--port", "0", "--threads", "2"});
  const std::uint16_t port = port_of(process.first_line());
  TestClient c(port);
  // 16 robots for 3,000 s: tens of CPU seconds, so the step is still running at the signal however
  // fast the machine (one robot alone finished within the 200 ms on an idle one).
  json robots = json::array();
  for (const char* id : {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j", "k", "l", "m", "n", "o", "p"}) {
    robots.push_back(robot(id, "bond-graph", 0, 1, 1));
  }
  const std::string sim = sim_of(c.result("sim.create", {{"robots", robots}}));
  const json request = c.request("sim.step", {{"sim", sim}, {"dt", 3000}});
  c.send_line(request.dump());
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(process.signal_and_wait(SIGTERM), 0);
  const json answer = c.wait_for(request.at("id"), 5s);
  // Cut short at a sample boundary, and said so.
  EXPECT_EQ(answer.at("error").at("code"), -32603) << answer.dump();
  EXPECT_GT(answer.at("error").at("data").at("t").get<double>(), 0.0);
  EXPECT_TRUE(c.closed_by_server());
}

}  // namespace
}  // namespace twomr::server::testing
