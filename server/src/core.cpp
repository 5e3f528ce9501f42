#include "core.hpp"

#include <algorithm>
#include <iostream>
#include <thread>

#include "sim_entry.hpp"

namespace twomr::server {

void Logger::line(const std::string& text) {
  if (!enabled_) return;
  // Lines quote client text (method names, ids): cut long ones, and neutralise control bytes so
  // that a client can neither forge a log line with "\n" nor send escape sequences to a terminal.
  constexpr std::size_t kMaxLine = 400;
  std::string clean = text.size() > kMaxLine ? text.substr(0, kMaxLine) + "..." : text;
  for (char& c : clean) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) c = '?';
  }
  std::lock_guard lock(mutex_);
  std::cerr << "twomr-server: " << clean << '\n' << std::flush;
}

std::optional<std::string> Registry::reserve() {
  std::lock_guard lock(mutex_);
  if (entries_.size() + reserved_ >= max_) return std::nullopt;
  ++reserved_;
  return "sim-" + std::to_string(next_id_++);
}

void Registry::release() {
  std::lock_guard lock(mutex_);
  if (reserved_ > 0) --reserved_;
}

void Registry::add(std::shared_ptr<SimEntry> entry) {
  std::lock_guard lock(mutex_);
  if (reserved_ > 0) --reserved_;
  entries_[entry->id()] = std::move(entry);
}

void Registry::remove(const std::string& id) {
  std::lock_guard lock(mutex_);
  entries_.erase(id);
}

std::shared_ptr<SimEntry> Registry::find(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = entries_.find(id);
  return it == entries_.end() ? nullptr : it->second;
}

std::vector<std::shared_ptr<SimEntry>> Registry::all() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<SimEntry>> out;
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

namespace {
std::size_t worker_count(const ServerConfig& config) {
  if (config.threads > 0) return config.threads;
  return std::max<std::size_t>(2, std::thread::hardware_concurrency());
}
}  // namespace

ServerCore::ServerCore(ServerConfig c)
    : config(std::move(c)),
      log(config.log),
      worker_threads(worker_count(config)),
      workers(worker_threads),
      registry(config.limits.max_simulations),
      pictures(config.limits.max_image_px) {
  request_limits.max_robots = config.limits.max_robots;
  request_limits.max_step_s = config.limits.max_step_s;
  request_limits.max_image_px = config.limits.max_image_px;
}

void ServerCore::session_closed(std::uint64_t id, std::uint64_t dropped, std::size_t max_queued) {
  {
    std::lock_guard lock(sessions_mutex);
    sessions.erase(id);
    dropped_by_closed_sessions += dropped;
    max_queued_bytes_seen = std::max(max_queued_bytes_seen, max_queued);
  }
  sessions_changed.notify_all();
}

}  // namespace twomr::server
