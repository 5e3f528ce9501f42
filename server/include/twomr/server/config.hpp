#pragma once
// What twomr-server is told on its command line, with the defaults of `twomr-server --help`.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace twomr::server {

// Exceeding one of these is JSON-RPC -32006 with data naming it (max_message_bytes: -32600).
struct ServerLimits {
  std::size_t max_message_bytes = 8u << 20;  // one line of input
  std::size_t max_simulations = 256;         // alive at once (kept scenarios included)
  std::size_t max_robots = 64;               // per simulation or scenario
  double max_step_s = 3600.0;                // sim time one sim.step or scenario.run advances
  int max_image_px = 4096;                   // width and height of a picture
  std::size_t max_connections = 256;         // open at once
  // Samples one simulation may record, counted per robot: a sample is 80 bytes kept and about
  // 200 bytes of sim.trajectory answer, so this bounds what a run without an end, a tiny
  // sample_dt or one trajectory request can cost (4e6: 320 MB kept, under 1 GB to answer).
  std::size_t max_samples = 4'000'000;
};

struct ServerConfig {
  std::string bind = "127.0.0.1";
  std::uint16_t port = 7878;
  std::size_t threads = 0;     // simulation workers; 0 = the hardware's concurrency (at least 2)
  std::size_t io_threads = 2;  // socket threads (never run physics)
  std::optional<std::string> token;  // required by `auth` when set
  ServerLimits limits;

  // Flow control, per connection (not flags; tests shrink them).
  std::size_t subscription_buffer = 256;       // undelivered sim.state per subscription
  std::size_t max_subscriptions = 64;          // per connection (each may buffer the above)
  std::size_t max_pending_requests = 256;      // requests in flight before reading pauses
  std::size_t max_queued_bytes = 16u << 20;    // unsent output before reading pauses
  std::chrono::milliseconds work_slice{20};    // integration per turn before others' work runs
  std::chrono::milliseconds shutdown_grace{5000};
  bool log = true;  // one line per connection open/close and per error, on stderr
};

struct CommandLine {
  ServerConfig config;
  bool help = false;
};

// Throws std::invalid_argument naming the bad flag. --token-file is read here.
CommandLine parse_command_line(const std::vector<std::string>& args);
std::string usage();
// The first line of the file with surrounding white space stripped; throws std::runtime_error
// if the file cannot be read or the token is empty.
std::string read_token_file(const std::string& path);

}  // namespace twomr::server
