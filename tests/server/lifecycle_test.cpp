// A server's whole life in one process: started, used, stopped and destroyed many times over, it
// must leave nothing behind. A handler left queued in the io_context at stop() once owned the
// server itself (a reference cycle), so the registry and every Simulation in it outlived ~Server:
// LeakSanitizer saw it at exit under load, and each leaked server kept its descriptors (listening
// socket, epoll and event fds), which is what these tests count in any build.
#include "server_test_util.hpp"

#include <filesystem>

namespace twomr::server::testing {
namespace {

std::size_t open_descriptors() {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator("/proc/self/fd")) ++n;
  return n;
}

// The stop that raced with the I/O threads most often: nothing to wait for, so stop() reached
// io.stop() microseconds after posting the acceptor's close.
TEST(Lifecycle, StartAndStopRightAwayLeavesNoDescriptorBehind) {
  { Server warm_up(quiet_config()); warm_up.start(); }  // one-time allocations (services, locale)
  const std::size_t before = open_descriptors();
  for (int k = 0; k < 50; ++k) {
    Server server(quiet_config());
    server.start();
    server.stop();
  }
  EXPECT_EQ(open_descriptors(), before);
}

// What the fixture-based suites do: a simulation left in the registry, a run still going, a
// connection still open when the server stops.
TEST(Lifecycle, StoppingWithSimulationsRunsAndConnectionsLeavesNoDescriptorBehind) {
  { Server warm_up(quiet_config()); warm_up.start(); }
  const std::size_t before = open_descriptors();
  for (int k = 0; k < 10; ++k) {
    Server server(quiet_config());
    server.start();
    TestClient c(server.port());
    const std::string sim = sim_of(c.result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
    c.result("sim.step", {{"sim", sim}, {"dt", 0.05}});
    c.result("sim.run", {{"sim", sim}, {"rate", 1.0}});  // paced: waits on its timer
    const std::string other = sim_of(c.result("sim.create", {{"robots", {robot("s", "newton-euler", 0, 1, 1)}}}));
    c.result("sim.run", {{"sim", other}});  // as fast as possible
    server.stop();
    EXPECT_EQ(c.notification("sim.finished").at("params").at("reason"), "paused");
    EXPECT_EQ(c.notification("sim.finished").at("params").at("reason"), "paused");
    EXPECT_TRUE(c.closed_by_server());
  }
  EXPECT_EQ(open_descriptors(), before);
}

}  // namespace
}  // namespace twomr::server::testing
