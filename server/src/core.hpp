#pragma once
// What every session and simulation of one server shares: configuration, the I/O context, the
// worker pool, the simulation registry and the log.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/thread_pool.hpp>

#include "pictures.hpp"
#include "twomr/protocol/requests.hpp"
#include "twomr/server/config.hpp"

namespace twomr::server {

class Session;
class SimEntry;

class Logger {
 public:
  explicit Logger(bool enabled) : enabled_(enabled) {}
  // One line on stderr; never given a token or a request's params.
  void line(const std::string& text);

 private:
  bool enabled_;
  std::mutex mutex_;
};

// Simulations by id. A slot is reserved before a simulation is built (so that the limit holds
// while several are built at once) and becomes an entry when it is added.
class Registry {
 public:
  explicit Registry(std::size_t max_simulations) : max_(max_simulations) {}
  // A fresh id with a reserved slot, or nullopt when the limit is reached.
  std::optional<std::string> reserve();
  void release();                              // a reservation that will not be added
  void add(std::shared_ptr<SimEntry> entry);   // consumes a reservation
  void remove(const std::string& id);          // frees the slot
  std::shared_ptr<SimEntry> find(const std::string& id) const;
  std::vector<std::shared_ptr<SimEntry>> all() const;
  std::size_t size() const;
  std::size_t robots() const;

 private:
  const std::size_t max_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<SimEntry>> entries_;
  std::size_t reserved_ = 0;
  std::uint64_t next_id_ = 1;
};

// Members are destroyed in reverse order: the registry (and its simulations) first, then the
// worker pool and the io_context, which destroy the handlers left queued at shutdown. Those may
// still log (an unanswered Reply does), so the log is declared before both.
struct ServerCore {
  explicit ServerCore(ServerConfig config);

  ServerConfig config;
  Logger log;
  protocol::RequestLimits request_limits;
  std::size_t worker_threads;
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
  boost::asio::io_context io;
  boost::asio::thread_pool workers;
  Registry registry;
  Pictures pictures;  // immutable; any thread may draw
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> next_subscription{1};

  // Open sessions, for stats and shutdown.
  std::mutex sessions_mutex;
  std::condition_variable sessions_changed;
  std::map<std::uint64_t, std::weak_ptr<Session>> sessions;
  std::uint64_t connections_accepted = 0;
  std::uint64_t connections_refused = 0;
  std::uint64_t dropped_by_closed_sessions = 0;
  std::size_t max_queued_bytes_seen = 0;

  std::vector<std::string> methods;  // what this server answers, for server.info
  void session_closed(std::uint64_t id, std::uint64_t dropped, std::size_t max_queued);
};

}  // namespace twomr::server
