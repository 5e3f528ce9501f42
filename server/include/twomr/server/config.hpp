#pragma once
// What twomr-server is told on its command line, with the defaults of `twomr-server --help`.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace twomr::server {

class Clock;

// Half of the memory this process may use: the machine's RAM, or its cgroup's limit if lower.
std::size_t default_memory_budget_mb();

// Exceeding one of these is JSON-RPC -32006 with data naming it (max_message_bytes: -32600).
struct ServerLimits {
  std::size_t max_message_bytes = 8u << 20;  // one line of input
  std::size_t max_simulations = 256;         // alive at once (kept scenarios included)
  // Per simulation or scenario: a cap on what one request may ask to build and step together
  // (a swarm of thousands is ordinary); memory is what memory_budget_mb protects.
  std::size_t max_robots = 16384;
  double max_step_s = 3600.0;                // sim time one sim.step or scenario.run advances
  int max_image_px = 4096;                   // width and height of a picture
  std::size_t max_connections = 256;         // open at once
  // Samples one simulation keeps, counted per robot: the window of its latest samples (older ones
  // are dropped as it goes, so a run without an end never stops for it), and the most samples a
  // scenario.run may answer with. It bounds what one sim.trajectory answer can cost (kept, and
  // again while it is written), which the memory budget does not count.
  std::size_t max_samples = 4'000'000;
  // What all simulations together may hold, estimated from their robots and recorded samples
  // (memory_budget.hpp); past it, creating or advancing is refused naming --memory-budget-mb.
  std::size_t memory_budget_mb = default_memory_budget_mb();
};

struct ServerConfig {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 7878;
  std::size_t threads = 0;     // simulation workers; 0 = the hardware's concurrency (at least 2)
  std::size_t io_threads = 2;  // socket threads (never run physics)
  std::optional<std::string> token;  // required by `auth` when set
  // Listening beyond loopback without a token is refused at start unless this is set.
  bool insecure = false;
  ServerLimits limits;

  // Flow control, per connection (not flags; tests shrink them).
  std::size_t subscription_buffer = 256;       // undelivered sim.state per subscription
  std::size_t max_subscriptions = 64;          // per connection (each may buffer the above)
  std::size_t max_pending_requests = 256;      // requests in flight before reading pauses
  std::size_t max_queued_bytes = 16u << 20;    // unsent output before reading pauses
  std::chrono::milliseconds work_slice{20};    // integration per turn before others' work runs
  std::chrono::milliseconds shutdown_grace{5000};
  bool log = true;  // one line per connection open/close and per error, on stderr
  // The wall clock of pacing, uptime and the log's per-second budget (not a flag; tests pass a
  // ManualClock). Null: the real steady clock.
  std::shared_ptr<Clock> clock;
};

struct CommandLine {
  ServerConfig config;
  bool help = false;
};

// Throws std::invalid_argument naming the bad flag. --token-file is read here.
CommandLine parse_command_line(const std::vector<std::string>& args);
std::string usage();
// Throws std::invalid_argument, saying how to add a token or accept the risk, if the config would
// listen on an address beyond loopback without a token and without `insecure`. Server::start
// checks it too.
void check_exposure(const ServerConfig& config);
// The first line of the file with surrounding white space stripped; throws std::runtime_error
// if the file cannot be read or the token is empty.
std::string read_token_file(const std::string& path);

}  // namespace twomr::server
