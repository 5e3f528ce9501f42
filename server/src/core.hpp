#pragma once
// What every session and simulation of one server shares: configuration, the clock, the I/O
// context, the worker pool, the memory budget, the simulation registry, the open connections and
// the log.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/thread_pool.hpp>

#include "connections.hpp"
#include "memory_budget.hpp"
#include "pictures.hpp"
#include "registry.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/server/clock.hpp"
#include "twomr/server/config.hpp"

namespace twomr::server {

class Session;

class Logger {
 public:
  explicit Logger(bool enabled) : enabled_(enabled) {}
  // One line on stderr; never given a token or a request's params.
  void line(const std::string& text);

 private:
  bool enabled_;
  std::mutex mutex_;
};

// Members are destroyed in reverse order: the registry (and its simulations) first, then the
// worker pool and the io_context, which destroy the handlers left queued at shutdown. Those may
// still log (an unanswered Reply does) and give back memory charges and registry slots, so the
// log, the clock and the memory budget are declared before both.
struct ServerCore {
  explicit ServerCore(ServerConfig config);

  ServerConfig config;
  Logger log;
  std::shared_ptr<Clock> clock;  // config.clock, or the steady clock
  protocol::RequestLimits request_limits;
  std::size_t worker_threads;
  Clock::time_point started;
  MemoryBudget memory;
  boost::asio::io_context io;
  boost::asio::thread_pool workers;
  Registry registry;
  Pictures pictures;  // immutable; any thread may draw
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> next_subscription{1};

  Connections connections;
  std::vector<std::string> methods;  // what this server answers, for server.info
};

}  // namespace twomr::server
