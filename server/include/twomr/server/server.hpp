#pragma once
// The twomr simulation server: JSON-RPC 2.0 over TCP (docs/protocol.md "Transport"), many simulations at once.
//
// Threads: `io_threads` run the sockets (reading, framing, envelope parsing, writing) and answer
// the cheap methods; `threads` workers (an asio::thread_pool) run everything that integrates,
// builds models or renders. Each simulation is an actor on its own strand of the worker pool:
// requests to it apply one at a time in arrival order, and long work (sim.step, sim.run,
// scenario.run) is cut into slices of `work_slice` at sample boundaries so that other simulations
// and queued requests run in between without changing any result.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "twomr/server/config.hpp"

namespace twomr::server {

// Counters for tests and operators.
struct ServerStats {
  std::size_t connections = 0;
  std::size_t simulations = 0;
  std::size_t queued_bytes = 0;          // unsent output over all connections now
  std::size_t queued_messages = 0;
  std::size_t max_queued_bytes_seen = 0;  // the largest any one connection's queue has been
  std::uint64_t notifications_dropped = 0;
  std::uint64_t connections_accepted = 0;
  std::uint64_t connections_refused = 0;  // over max_connections
};

class Server {
 public:
  explicit Server(ServerConfig config);
  ~Server();  // stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds, listens and starts the threads; throws std::system_error if the address is unusable.
  void start();
  std::uint16_t port() const;    // the real port (after --port 0)
  // What start() did with the state directory's logs, one line per file (docs/protocol.md "Durability").
  const std::vector<std::string>& restore_report() const;
  std::string address() const;   // "ADDR:PORT"

  // Handles SIGINT and SIGTERM, calls on_ready (the moment to announce the address), blocks until
  // a signal arrives or stop() is called from elsewhere, then stops.
  void run_until_signal(const std::function<void()>& on_ready = {});
  // Stops accepting, pauses every run, stops reading, answers what is in flight and flushes it
  // (up to shutdown_grace), closes the connections and joins the threads. Idempotent.
  void stop();

  ServerStats stats() const;
  const ServerConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace twomr::server
