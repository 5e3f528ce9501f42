// Real-time pacing (on a manual clock), pausing, subscription cadence, and bounded memory for
// clients that never read.
#include "server_test_util.hpp"

#include <atomic>
#include <cmath>

#include "twomr/server/clock.hpp"

namespace twomr::server::testing {
namespace {

class Timing : public ServerFixture {};

// Pacing on a ManualClock: the wall clock moves only when the test moves it, and a paced run that
// has caught up with it waits on its timer, which is how the test knows the server is done.
class Paced : public ServerFixture {
 protected:
  void SetUp() override {
    ServerConfig config = quiet_config();
    config.clock = clock;
    start(config);
  }
  // Moves the wall clock on, then waits until the run has taken every sample now due.
  void advance(std::chrono::milliseconds by) {
    clock->advance(by);
    ASSERT_TRUE(clock->wait_for_pending()) << "the run should be waiting for its next sample again";
  }
  double sim_time(TestClient& c, const std::string& sim) { return c.result("sim.state", {{"sim", sim}}).at("t"); }

  std::shared_ptr<ManualClock> clock = std::make_shared<ManualClock>();
};

constexpr double kSampleDt = 0.01;

// Sim time stays within half a sample of rate x wall time since the run began.
void expect_paced(double t_s, double rate, double wall_s) {
  EXPECT_LE(std::abs(t_s - rate * wall_s), 0.5 * kSampleDt + 1e-9) << "t " << t_s << " s after " << wall_s << " s";
}

TEST_F(Paced, RateOneKeepsToTheWallClockAndPauseStopsIt) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "bond-graph", 0, 1, 1)}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  ASSERT_TRUE(clock->wait_for_pending());  // waiting for its first sample
  EXPECT_EQ(sim_time(*c, sim), 0.0);
  advance(150ms);
  const double first = sim_time(*c, sim);
  expect_paced(first, 1.0, 0.15);
  advance(1000ms);
  const double second = sim_time(*c, sim);
  expect_paced(second, 1.0, 1.15);
  EXPECT_NEAR(second - first, 1.0, kSampleDt);

  const double paused_t = c->result("sim.pause", {{"sim", sim}}).at("t");
  EXPECT_EQ(c->notification("sim.finished").at("params").at("reason"), "paused");
  EXPECT_EQ(clock->pending(), 0u) << "a paused run waits for nothing";
  clock->advance(200ms);
  EXPECT_EQ(sim_time(*c, sim), paused_t);
  EXPECT_EQ(c->result("sim.list").at("simulations")[0].at("running"), false);
}

TEST_F(Paced, RateTwoRunsTwiceAsFast) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 2}, {"duration", 100}});
  ASSERT_TRUE(clock->wait_for_pending());
  advance(100ms);
  const double first = sim_time(*c, sim);
  expect_paced(first, 2.0, 0.1);
  advance(500ms);
  const double second = sim_time(*c, sim);
  expect_paced(second, 2.0, 0.6);
  EXPECT_NEAR((second - first) / 0.5, 2.0, kSampleDt / 0.5);
}

TEST_F(Paced, CommandWhileRunningTakesEffectAtTheNextSampleBoundary) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {json{{"id", "r"}, {"model", "newton-euler"}}}}}));
  c->result("sim.run", {{"sim", sim}, {"rate", 1}});
  ASSERT_TRUE(clock->wait_for_pending());
  advance(200ms);
  const double at = c->result("sim.command", {{"sim", sim}, {"robot", "r"}, {"torque", {0, 1, -1}}}).at("t");
  EXPECT_GT(at, 0.1);
  // On a sample boundary (k * 0.01).
  EXPECT_NEAR(at / 0.01, std::round(at / 0.01), 1e-6);
  advance(200ms);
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

// Each notification is sent when the wall clock reaches its sim time: the test moves the clock a
// sample at a time and, after each step, reads what has been sent by then (a sim.state answer
// comes after every notification its simulation sent before it).
TEST_F(Paced, PacedSubscriptionArrivesInWallTime) {
  auto c = connect();
  const std::string sim = sim_of(c->result("sim.create", {{"robots", {robot("r", "newton-euler", 0, 1, 1)}}}));
  c->result("sim.subscribe", {{"sim", sim}, {"every", 0.1}});
  c->result("sim.run", {{"sim", sim}, {"duration", 0.6}, {"rate", 1}});
  ASSERT_TRUE(clock->wait_for_pending());
  std::vector<double> arrivals, times;
  for (int k = 1; k <= 60; ++k) {
    if (k < 60) {
      advance(10ms);
    } else {
      clock->advance(10ms);  // the last sample ends the run: nothing to wait for after it
      c->notification("sim.finished");
    }
    sim_time(*c, sim);
    for (auto it = c->notifications.begin(); it != c->notifications.end();) {
      if (it->at("method") == "sim.state") {
        arrivals.push_back(0.01 * k);
        times.push_back(it->at("params").at("t"));
        it = c->notifications.erase(it);
      } else {
        ++it;
      }
    }
  }
  ASSERT_EQ(arrivals.size(), 6u);
  for (std::size_t j = 0; j < arrivals.size(); ++j) {
    EXPECT_NEAR(times[j], 0.1 * static_cast<double>(j + 1), 1e-9);
    EXPECT_NEAR(arrivals[j], times[j], 0.5 * kSampleDt + 1e-9) << "notification " << j;
  }
  // Six notifications 0.1 s of sim time apart take 0.5 s between the first and the last.
  EXPECT_NEAR(arrivals.back() - arrivals.front(), 0.5, kSampleDt);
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
  // buffers are full it holds what is left, and it stays so. On a loaded machine (the sanitizer
  // job runs four tests at once) the server drains slowly and the filling lasts longer: the wait
  // is bounded at 60 s, and a quiet run leaves it after about a second.
  std::size_t queued = 0;
  int unchanged = 0;
  for (int k = 0; k < 600 && unchanged < 5; ++k) {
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
