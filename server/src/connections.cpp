#include "connections.hpp"

#include <algorithm>

namespace twomr::server {

std::shared_ptr<Session> Connections::open(const std::function<std::shared_ptr<Session>(std::uint64_t id)>& make) {
  std::lock_guard lock(mutex_);
  if (sessions_.size() >= max_) {
    ++counts_.refused;
    return nullptr;
  }
  ++counts_.accepted;
  const std::uint64_t id = next_id_++;
  auto session = make(id);
  sessions_[id] = session;
  return session;
}

void Connections::closed(std::uint64_t id, std::uint64_t dropped, std::size_t max_queued_bytes) {
  {
    std::lock_guard lock(mutex_);
    sessions_.erase(id);
    counts_.dropped_by_closed += dropped;
    counts_.max_queued_bytes_seen = std::max(counts_.max_queued_bytes_seen, max_queued_bytes);
  }
  changed_.notify_all();
}

std::vector<std::shared_ptr<Session>> Connections::sessions() const {
  std::vector<std::shared_ptr<Session>> out;
  std::lock_guard lock(mutex_);
  for (const auto& [id, weak] : sessions_) {
    if (auto session = weak.lock()) out.push_back(std::move(session));
  }
  return out;
}

void Connections::wait_until_none(std::chrono::milliseconds limit) {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, limit, [this] { return sessions_.empty(); });
}

Connections::Counts Connections::counts(std::vector<std::shared_ptr<Session>>* open_sessions) const {
  std::lock_guard lock(mutex_);
  Counts out = counts_;
  out.open = sessions_.size();
  if (open_sessions) {
    for (const auto& [id, weak] : sessions_) {
      if (auto session = weak.lock()) open_sessions->push_back(std::move(session));
    }
  }
  return out;
}

}  // namespace twomr::server
