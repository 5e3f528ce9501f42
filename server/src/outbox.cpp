#include "outbox.hpp"

#include <algorithm>

namespace twomr::server {

Outbox::Outbox(std::size_t per_key_limit) : per_key_limit_(std::max<std::size_t>(per_key_limit, 1)) {}

void Outbox::push(std::string line) {
  std::lock_guard lock(mutex_);
  bytes_ += line.size() + 1;
  max_bytes_seen_ = std::max(max_bytes_seen_, bytes_);
  items_.push_back(Item{std::move(line), {}, 0});
}

void Outbox::push_droppable(const std::string& key, std::string line, std::size_t insert_at) {
  std::lock_guard lock(mutex_);
  KeyState& state = keys_[key];
  if (state.queued.size() >= per_key_limit_) {
    erase_locked(state.queued.front());
    state.queued.pop_front();
    ++state.dropped_unreported;
    ++dropped_total_;
  }
  bytes_ += line.size() + 1;
  max_bytes_seen_ = std::max(max_bytes_seen_, bytes_);
  items_.push_back(Item{std::move(line), key, insert_at});
  state.queued.push_back(std::prev(items_.end()));
}

void Outbox::erase_locked(std::list<Item>::iterator it) {
  bytes_ -= it->line.size() + 1;
  items_.erase(it);
}

bool Outbox::pop(std::string& out, std::size_t max_bytes) {
  std::lock_guard lock(mutex_);
  if (items_.empty()) return false;
  while (!items_.empty() && (out.empty() || out.size() < max_bytes)) {
    auto it = items_.begin();
    const std::size_t queued_size = it->line.size();
    if (!it->key.empty()) {
      auto key = keys_.find(it->key);
      if (key != keys_.end()) {
        if (key->second.dropped_unreported > 0) {
          it->line.insert(it->insert_at, "\"dropped\":" + std::to_string(key->second.dropped_unreported) + ",");
          key->second.dropped_unreported = 0;
        }
        key->second.queued.pop_front();
        if (key->second.queued.empty() && key->second.dropped_unreported == 0) keys_.erase(key);
      }
    }
    out.append(it->line);
    out.push_back('\n');
    bytes_ -= queued_size + 1;
    items_.erase(it);
  }
  return true;
}

void Outbox::forget(const std::string& key) {
  std::lock_guard lock(mutex_);
  auto state = keys_.find(key);
  if (state == keys_.end()) return;
  for (auto it : state->second.queued) erase_locked(it);
  keys_.erase(state);
}

std::size_t Outbox::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

std::size_t Outbox::messages() const {
  std::lock_guard lock(mutex_);
  return items_.size();
}

std::size_t Outbox::max_bytes_seen() const {
  std::lock_guard lock(mutex_);
  return max_bytes_seen_;
}

std::uint64_t Outbox::dropped_total() const {
  std::lock_guard lock(mutex_);
  return dropped_total_;
}

}  // namespace twomr::server
