// Real-time pacing, pausing, subscription cadence, and bounded memory for clients that never read.
#include "server_test_util.hpp"

#include <atomic>
#include <cmath>

namespace twomr::server::testing {
namespace {

class Timing : public ServerFixture {};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Sim time read with sim.state, and the wall-clock interval (s since t0) it was read in.
struct ClockReading {
  double wall_before_s, wall_after_s, t_s;
};

ClockReading read_clock(TestClient& c, const std::string& sim, std::chrono::steady_clock::time_point t0) {
  const double before = seconds_since(t0);
  const double t = c.result("sim.state", {{"sim", sim}}).at("t");
  return {before, seconds_since(t0), t};
}

// The pace between two readings is known only within the round trips that read them (and half a
// sample of pacing at each end): the test asks that this range meets rate x (1 +- 5 %), so that a
// loaded machine widens the range instead of failing the check.
void expect_rate(const ClockReading& a, const ClockReading& b, double rate, double sample_dt_s) {
  const double sim_s = b.t_s - a.t_s;
  const double slowest = (sim_s - sample_dt_s) / (b.wall_after_s - a.wall_before_s);
  const double fastest = (sim_s + sample_dt_s) / (b.wall_before_s - a.wall_after_s);
  EXPECT_LE(slowest, rate * 1.05) << sim_s << " s of sim time in about " << (b.wall_before_s - a.wall_before_s) << " s";
  EXPECT_GE(fastest, rate * 0.95) << sim_s << " s of sim time in about " << (b.wall_before_s - a.wall_before_s) << " s";
}

TEST_F(Timing, RateOneKeepsToTheWallClockAndPauseStopsIt) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "bond-graph", 0, 1, 1)}}}));
  const auto t0 = std::chrono::steady_clock::now();
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  std::this_thread::sleep_for(150ms);
  const ClockReading first = read_clock(*c, sim, t0);
  std::this_thread::sleep_for(1000ms);
  const ClockReading second = read_clock(*c, sim, t0);
  expect_rate(first, second, 1.0, 0.01);

  const double paused_t = c->result("sim.pause", {{"sim", sim}}).at("t");
  EXPECT_EQ(c->notification("sim.finished").at("params").at("reason"), "paused");
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(c->result("sim.state", {{"sim", sim}}).at("t").get<double>(), paused_t);
  EXPECT_EQ(c->result("sim.list").at("simulations")[0].at("running"), false);
}

TEST_F(Timing, RateTwoRunsTwiceAsFast) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  const auto t0 = std::chrono::steady_clock::now();
  c->result("sim.run", {{"sim", sim}, {"rate", 2}, {"duration", 100}});
  std::this_thread::sleep_for(100ms);
  const ClockReading first = read_clock(*c, sim, t0);
  std::this_thread::sleep_for(500ms);
  const ClockReading second = read_clock(*c, sim, t0);
  expect_rate(first, second, 2.0, 0.01);
}

TEST_F(Timing, CommandWhileRunningTakesEffectAtTheNextSampleBoundary) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  std::this_thread::sleep_for(200ms);
  const double at = c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"torque", {0, 1, -1}}}).at("t");
  EXPECT_GT(at, 0.1);
  // On a sample boundary (k * 0.01).
  EXPECT_NEAR(at / 0.01, std::round(at / 0.01), 1e-6);
  std::this_thread::sleep_for(200ms);
  c->result("sim.pause", {{"sim", sim}});
  const json tr = c->result("sim.trajectory", {{"sim", sim}}).at("robots")[0];
  // At rest until the command's time, moving after it.
  for (std::size_t k = 0; k < tr.at("t").size(); ++k) {
    const double t = tr.at("t")[k];
    const double y = tr.at("y")[k];
    if (t <= at + 1e-9) {
      EXPECT_EQ(y, 0.0) << "t " << t;
    }
  }
  EXPECT_LT(tr.at("y").back().get<double>(), 0.0);
}

TEST_F(Timing, SubscriptionsDeliverTheirCadenceDuringARun) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  const std::string fast = c->result("sim.subscribe", {{"sim", sim}, {"every", 0.05}}).at("subscription");
  const std::string slow = c->result("sim.subscribe", {{"sim", sim}, {"every", 0.25}}).at("subscription");
  c->result("sim.run", {{"sim", sim}, {"duration", 1.0}});
  c->notification("sim.finished");
  std::vector<double> fast_t, slow_t;
  for (const auto& n : c->notifications) {
    if (n.at("method") != "sim.state") continue;
    (n.at("params").at("subscription") == fast ? fast_t : slow_t).push_back(n.at("params").at("t"));
  }
  ASSERT_EQ(fast_t.size(), 20u);
  ASSERT_EQ(slow_t.size(), 4u);
  for (std::size_t k = 0; k < fast_t.size(); ++k) EXPECT_NEAR(fast_t[k], 0.05 * (k + 1), 1e-9);
  for (std::size_t k = 0; k < slow_t.size(); ++k) EXPECT_NEAR(slow_t[k], 0.25 * (k + 1), 1e-9);
}

TEST_F(Timing, PacedSubscriptionArrivesInWallTime) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.subscribe", {{"sim", sim}, {"every", 0.1}});
  c->result("sim.run", {{"sim", sim}, {"duration", 0.6}, {"rate", 1}});
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<double> arrivals;
  for (int k = 0; k < 6; ++k) {
    c->notification("sim.state", 5s);
    arrivals.push_back(seconds_since(t0));
  }
  // Six notifications 0.1 s of sim time apart take about 0.5 s between the first and the last.
  EXPECT_NEAR(arrivals.back() - arrivals.front(), 0.5, 0.15);
}

// A client subscribes to every sample and never reads: the server keeps at most the
// subscription's buffer of notifications for it, drops the oldest, and accounts for each one.
TEST_F(Timing, AClientThatNeverReadsHoldsBoundedServerMemory) {
  auto slow = std::make_unique<TestClient>(port, 4096);
  const std::string sim = sim_of(slow->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  slow->result("sim.subscribe", {{"sim", sim}, {"every", 0.01}});
  slow->result("sim.run", {{"sim", sim}, {"duration", 60.0}});  // 6000 notifications

  auto observer = connect();
  std::size_t max_messages = 0;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (observer->result("sim.list").at("simulations")[0].at("running") == true &&
         std::chrono::steady_clock::now() < deadline) {
    max_messages = std::max(max_messages, server->stats().queued_messages);
    std::this_thread::sleep_for(5ms);
  }
  const ServerStats stats = server->stats();
  EXPECT_LE(max_messages, 256u + 1u);        // the subscription's buffer (+ sim.finished)
  EXPECT_LE(stats.queued_messages, 256u + 1u);
  EXPECT_GT(stats.notifications_dropped, 0u);
  // One notification is a few hundred bytes: the queue never grew past a few hundred of them.
  EXPECT_LT(stats.max_queued_bytes_seen, 256u * 2048u);

  // Reading now: every multiple of `every` is either delivered or counted in a `dropped`.
  std::uint64_t accounted = 0;
  double last_t = 0;
  for (;;) {
    const json m = slow->read(10s);
    if (m.at("method") == "sim.finished") break;
    ASSERT_EQ(m.at("method"), "sim.state");
    accounted += 1 + m.at("params").value("dropped", 0u);
    last_t = m.at("params").at("t");
  }
  EXPECT_DOUBLE_EQ(last_t, 60.0);
  EXPECT_EQ(accounted, 6000u);
}

// Pipelined requests from a client that never reads: reading pauses once answers pile up, so the
// output queue stays bounded; nothing is lost once the client reads.
TEST_F(Timing, PipelinedRequestsFromAClientThatDoesNotReadAreThrottledNotLost) {
  ServerConfig config = quiet_config();
  config.max_queued_bytes = 256 * 1024;
  config.max_pending_requests = 64;
  start(config);
  TestClient c(port, 4096, 16384);
  const std::string sim = sim_of(c.result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  constexpr int kRequests = 20000;
  std::atomic<bool> sent{false};
  std::thread sender([&] {
    std::string all;
    for (int k = 0; k < kRequests; ++k) {
      all += R"({"jsonrpc":"2.0","id":)" + std::to_string(100 + k) + R"(,"method":"sim.state","params":{"sim":")" + sim + "\"}}\n";
    }
    c.send_raw(all);  // blocks while the server holds off reading
    sent = true;
  });
  // Whether the sender blocks depends on the kernel, not on the server: the server's receive
  // buffer may grow to tcp_rmem's maximum (32 MiB on the CI machines), more than all 20,000
  // requests, and a test that expected the sender to block failed there now and then. Nor does
  // the queue stay at the cap once reading has paused: the writer goes on moving it into the
  // server's send buffer while autotuning grows that (up to tcp_wmem's 4 MiB), and reading
  // resumes only when the queue is empty. What the server controls: the 10 MB of answers do not
  // fit in the kernel's buffers, so its queue reaches the cap, and it never holds more than the
  // cap plus what the requests in flight add; then nothing moves until the client reads.
  bool reached = false;
  for (int k = 0; k < 100 && !reached; ++k) {
    std::this_thread::sleep_for(100ms);
    reached = server->stats().max_queued_bytes_seen >= 256u * 1024u;
  }
  EXPECT_TRUE(reached) << "the answers should have piled up to the cap";
  // While autotuning still grows the send buffer the queue fills and empties; once the kernel's
  // buffers are full it holds what is left, and it stays so.
  std::size_t queued = 0;
  int unchanged = 0;
  for (int k = 0; k < 200 && unchanged < 5; ++k) {
    std::this_thread::sleep_for(100ms);
    const std::size_t now = server->stats().queued_bytes;
    unchanged = now == queued && now > 0 ? unchanged + 1 : 0;
    queued = now;
  }
  EXPECT_EQ(unchanged, 5) << "the server should have stopped taking requests (" << queued << " bytes queued)";
  const ServerStats stats = server->stats();
  // The cap, plus what the requests already in flight add when they finish.
  EXPECT_LE(stats.max_queued_bytes_seen, 256u * 1024u + 64u * 2048u);
  int received = 0;
  int expected_id = 100;
  while (received < kRequests) {
    const json m = c.read(20s);
    ASSERT_EQ(m.at("id"), expected_id++);  // one simulation: answers in order
    ++received;
  }
  sender.join();
  EXPECT_TRUE(sent.load());
}

}  // namespace
}  // namespace twomr::server::testing
