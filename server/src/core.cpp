#include "core.hpp"

#include <algorithm>
#include <iostream>
#include <thread>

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

namespace {
std::size_t worker_count(const ServerConfig& config) {
  if (config.threads > 0) return config.threads;
  return std::max<std::size_t>(2, std::thread::hardware_concurrency());
}
}  // namespace

ServerCore::ServerCore(ServerConfig c)
    : config(std::move(c)),
      log(config.log),
      clock(config.clock ? config.clock : std::make_shared<SteadyClock>()),
      worker_threads(worker_count(config)),
      started(clock->now()),
      memory(config.limits.memory_budget_mb),
      workers(worker_threads),
      registry(config.limits.max_simulations),
      pictures(config.limits.max_image_px),
      connections(config.limits.max_connections) {
  request_limits.max_robots = config.limits.max_robots;
  request_limits.max_step_s = config.limits.max_step_s;
  request_limits.max_image_px = config.limits.max_image_px;
}

}  // namespace twomr::server
