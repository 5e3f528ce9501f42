#include "registry.hpp"

#include <algorithm>

#include "sim_actor.hpp"

namespace twomr::server {

Registry::Slot::Slot(Slot&& other) noexcept : registry_(other.registry_), id_(std::move(other.id_)) {
  other.registry_ = nullptr;
}

Registry::Slot& Registry::Slot::operator=(Slot&& other) noexcept {
  if (this != &other) {
    release();
    registry_ = other.registry_;
    id_ = std::move(other.id_);
    other.registry_ = nullptr;
  }
  return *this;
}

Registry::Slot::~Slot() { release(); }

void Registry::Slot::release() {
  if (!registry_) return;
  std::lock_guard lock(registry_->mutex_);
  --registry_->reserved_;
  registry_ = nullptr;
}

void Registry::Slot::commit(std::shared_ptr<SimActor> actor) {
  if (!registry_) return;
  std::lock_guard lock(registry_->mutex_);
  --registry_->reserved_;
  registry_->entries_[id_] = std::move(actor);
  registry_ = nullptr;
}

std::optional<Registry::Slot> Registry::reserve() {
  std::lock_guard lock(mutex_);
  if (entries_.size() + reserved_ >= max_) return std::nullopt;
  ++reserved_;
  return Slot(this, "sim-" + std::to_string(next_id_++));
}

namespace {

// N of "sim-N", or 0.
std::uint64_t number_of(const std::string& id) {
  if (id.rfind("sim-", 0) != 0 || id.size() == 4 || id.size() > 24) return 0;
  std::uint64_t n = 0;
  for (std::size_t i = 4; i < id.size(); ++i) {
    if (id[i] < '0' || id[i] > '9') return 0;
    n = n * 10 + static_cast<std::uint64_t>(id[i] - '0');
  }
  return n;
}

}  // namespace

std::optional<Registry::Slot> Registry::reserve_named(const std::string& id) {
  std::lock_guard lock(mutex_);
  next_id_ = std::max(next_id_, number_of(id) + 1);
  if (entries_.count(id) != 0 || entries_.size() + reserved_ >= max_) return std::nullopt;
  ++reserved_;
  return Slot(this, id);
}

void Registry::skip_id(const std::string& id) {
  std::lock_guard lock(mutex_);
  next_id_ = std::max(next_id_, number_of(id) + 1);
}

void Registry::remove(const std::string& id) {
  std::shared_ptr<SimActor> gone;  // destroyed unlocked
  std::lock_guard lock(mutex_);
  if (auto it = entries_.find(id); it != entries_.end()) {
    gone = std::move(it->second);
    entries_.erase(it);
  }
}

std::shared_ptr<SimActor> Registry::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(id);
  return it == entries_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<SimActor>> Registry::all() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<SimActor>> out;
  out.reserve(entries_.size());
  for (const auto& [id, entry] : entries_) out.push_back(entry);
  return out;
}

std::size_t Registry::size() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}

std::size_t Registry::robots() const {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& [id, entry] : entries_) n += entry->robot_ids().size();
  return n;
}

}  // namespace twomr::server
