#pragma once
// The open connections (sessions) of one server: admission against max_connections, the counts
// ServerStats reports, and what shutdown walks through and waits on. Thread-safe.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace twomr::server {

class Session;

class Connections {
 public:
  explicit Connections(std::size_t max_connections) : max_(max_connections) {}
  Connections(const Connections&) = delete;
  Connections& operator=(const Connections&) = delete;

  // Registers the session make(id) builds under a fresh id, or returns null (and counts a
  // refusal) when max_connections are open.
  std::shared_ptr<Session> open(const std::function<std::shared_ptr<Session>(std::uint64_t id)>& make);
  // The session has closed: it no longer counts, but what it dropped and queued still does.
  void closed(std::uint64_t id, std::uint64_t dropped, std::size_t max_queued_bytes);
  std::vector<std::shared_ptr<Session>> sessions() const;
  // Blocks until none is open or `limit` has passed (real time: a stopping server's deadline).
  void wait_until_none(std::chrono::milliseconds limit);

  struct Counts {
    std::size_t open = 0;
    std::uint64_t accepted = 0;
    std::uint64_t refused = 0;
    std::uint64_t dropped_by_closed = 0;   // sim.state notifications closed sessions dropped
    std::size_t max_queued_bytes_seen = 0;  // over the closed sessions
  };
  // With `open_sessions`, also the sessions open at that moment (one snapshot with the counts).
  Counts counts(std::vector<std::shared_ptr<Session>>* open_sessions = nullptr) const;

 private:
  const std::size_t max_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::map<std::uint64_t, std::weak_ptr<Session>> sessions_;
  std::uint64_t next_id_ = 1;
  Counts counts_;
};

}  // namespace twomr::server
