#pragma once
// A connection's unsent output, in the order it was produced. Responses and events are kept until
// written; sim.state notifications are droppable: each subscription keeps at most `per_key_limit`
// of them queued, dropping its oldest, and the next one written carries "dropped": N. Thread-safe:
// workers push, the connection's writer pops.
#include <cstddef>
#include <cstdint>
#include <list>
#include <mutex>
#include <deque>
#include <string>
#include <unordered_map>

namespace twomr::server {

class Outbox {
 public:
  explicit Outbox(std::size_t per_key_limit);

  void push(std::string line);
  // `insert_at` is where `"dropped":N,` goes if needed (just after the params object's "{").
  void push_droppable(const std::string& key, std::string line, std::size_t insert_at);
  // Moves queued lines, each followed by "\n", into `out` until it holds at least `max_bytes`
  // (always at least one line if any is queued). Returns false if nothing was queued.
  bool pop(std::string& out, std::size_t max_bytes);
  // Drops whatever is queued under `key` (its subscription ended).
  void forget(const std::string& key);

  std::size_t bytes() const;
  std::size_t messages() const;
  std::size_t max_bytes_seen() const;
  std::uint64_t dropped_total() const;

 private:
  struct Item {
    std::string line;
    std::string key;  // empty: not droppable
    std::size_t insert_at = 0;
  };
  struct KeyState {
    std::deque<std::list<Item>::iterator> queued;
    std::uint64_t dropped_unreported = 0;
  };
  void erase_locked(std::list<Item>::iterator it);

  const std::size_t per_key_limit_;
  mutable std::mutex mutex_;
  std::list<Item> items_;
  std::unordered_map<std::string, KeyState> keys_;
  std::size_t bytes_ = 0;
  std::size_t max_bytes_seen_ = 0;
  std::uint64_t dropped_total_ = 0;
};

}  // namespace twomr::server
