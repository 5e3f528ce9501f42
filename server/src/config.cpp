#include "twomr/server/config.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <thread>

#include <boost/asio/ip/address.hpp>

namespace twomr::server {
namespace {

unsigned long long parse_count(const std::string& flag, const std::string& text, unsigned long long min,
                               unsigned long long max) {
  std::size_t used = 0;
  unsigned long long value = 0;
  try {
    if (text.empty() || text[0] == '-') throw std::invalid_argument("negative");
    value = std::stoull(text, &used, 10);
  } catch (const std::exception&) {
    throw std::invalid_argument(flag + ": expected a whole number, got '" + text + "'");
  }
  if (used != text.size()) throw std::invalid_argument(flag + ": expected a whole number, got '" + text + "'");
  if (value < min || value > max) {
    throw std::invalid_argument(flag + ": must be between " + std::to_string(min) + " and " + std::to_string(max));
  }
  return value;
}

double parse_seconds(const std::string& flag, const std::string& text) {
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    throw std::invalid_argument(flag + ": expected a number of seconds, got '" + text + "'");
  }
  if (used != text.size() || !std::isfinite(value) || !(value > 0)) {
    throw std::invalid_argument(flag + ": expected a finite number of seconds > 0, got '" + text + "'");
  }
  return value;
}

// cgroup v2's memory.max, or v1's limit_in_bytes; 0 when there is none (or it reads "max").
std::uint64_t cgroup_memory_limit() {
  for (const char* path : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
    std::ifstream in(path);
    std::string text;
    if (!(in >> text) || text == "max") continue;
    try {
      return std::stoull(text);
    } catch (const std::exception&) {
      continue;
    }
  }
  return 0;
}

}  // namespace

std::size_t default_memory_budget_mb() {
  std::uint64_t bytes = 0;
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page_size = ::sysconf(_SC_PAGE_SIZE);
  if (pages > 0 && page_size > 0) bytes = static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page_size);
  if (const std::uint64_t limit = cgroup_memory_limit(); limit > 0 && (bytes == 0 || limit < bytes)) bytes = limit;
  // Half: the rest is for what the estimate leaves out (answers being written, pictures) and for
  // the machine's other work. A machine that does not say gets a modest budget.
  const std::uint64_t mb = bytes > 0 ? bytes / 2 / (1u << 20) : 1024;
  return static_cast<std::size_t>(std::max<std::uint64_t>(mb, 64));
}

void check_exposure(const ServerConfig& config) {
  if (config.token || config.insecure) return;
  boost::system::error_code ec;
  auto address = boost::asio::ip::make_address(config.bind, ec);
  if (ec) return;  // start() reports an address it cannot use
  if (address.is_v6() && address.to_v6().is_v4_mapped()) {
    address = boost::asio::ip::make_address_v4(boost::asio::ip::v4_mapped, address.to_v6());
  }
  if (address.is_loopback()) return;
  throw std::invalid_argument("--bind " + config.bind +
                              " listens beyond this machine, and without a token anyone who can reach the port could "
                              "run simulations on it: add --token-file FILE (clients then call auth with the first "
                              "line of FILE), or pass --insecure to listen without one");
}

std::string usage() {
  const ServerConfig d;
  return "usage: twomr-server [options]\n"
         "  --bind ADDR              address to listen on (default " + d.bind + "; one beyond loopback\n"
         "                           needs --token-file or --insecure)\n"
         "  --port N                 TCP port, 0 picks a free one (default " + std::to_string(d.port) + ")\n"
         "  --threads N              simulation worker threads (default: hardware concurrency)\n"
         "  --io-threads N           socket threads (default " + std::to_string(d.io_threads) + ")\n"
         "  --token-file F           require `auth` with the first line of F\n"
         "  --insecure               allow a non-loopback --bind without --token-file\n"
         "  --max-message-bytes N    largest request line (default " + std::to_string(d.limits.max_message_bytes) + ")\n"
         "  --max-simulations N      simulations alive at once (default " + std::to_string(d.limits.max_simulations) + ")\n"
         "  --max-robots N           robots per simulation or scenario (default " + std::to_string(d.limits.max_robots) + ")\n"
         "  --max-step-s S           sim seconds one sim.step or scenario.run may advance (default 3600)\n"
         "  --max-image-px N         largest picture width or height (default " + std::to_string(d.limits.max_image_px) + ")\n"
         "  --max-connections N      connections open at once (default " + std::to_string(d.limits.max_connections) + ")\n"
         "  --max-samples N          robot-samples one simulation keeps: its latest, older ones are dropped\n"
         "                           (a scenario.run answer must hold all of its samples) (default " +
         std::to_string(d.limits.max_samples) + ")\n"
         "  --memory-budget-mb N     memory all simulations together may hold, estimated from their robots\n"
         "                           and recorded samples (default: half of this machine's, here " +
         std::to_string(d.limits.memory_budget_mb) + ")\n"
         "  --help                   this text\n"
         "Prints `twomr-server listening on ADDR:PORT` once it accepts connections; SIGINT/SIGTERM stop it.\n";
}

std::string read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("--token-file: cannot read " + path);
  std::string line;
  std::getline(in, line);
  const char* space = " \t\r\n\f\v";
  const auto first = line.find_first_not_of(space);
  if (first == std::string::npos) throw std::runtime_error("--token-file: the first line of " + path + " is empty");
  const auto last = line.find_last_not_of(space);
  return line.substr(first, last - first + 1);
}

CommandLine parse_command_line(const std::vector<std::string>& args) {
  CommandLine out;
  ServerConfig& c = out.config;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i];
    std::string value;
    bool has_value = false;
    if (const auto eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
      has_value = true;
    }
    auto next = [&]() -> const std::string& {
      if (!has_value) {
        if (i + 1 >= args.size()) throw std::invalid_argument(flag + ": needs a value");
        value = args[++i];
        has_value = true;
      }
      return value;
    };
    if (flag == "--help" || flag == "-h") {
      out.help = true;
    } else if (flag == "--bind") {
      c.bind = next();
      if (c.bind.empty()) throw std::invalid_argument("--bind: needs an address");
    } else if (flag == "--port") {
      c.port = static_cast<std::uint16_t>(parse_count(flag, next(), 0, 65535));
    } else if (flag == "--threads") {
      c.threads = parse_count(flag, next(), 1, 1024);
    } else if (flag == "--io-threads") {
      c.io_threads = parse_count(flag, next(), 1, 64);
    } else if (flag == "--token-file") {
      c.token = read_token_file(next());
    } else if (flag == "--insecure") {
      if (has_value) throw std::invalid_argument("--insecure: takes no value");
      c.insecure = true;
    } else if (flag == "--max-message-bytes") {
      c.limits.max_message_bytes = parse_count(flag, next(), 64, 1ull << 32);
    } else if (flag == "--max-simulations") {
      c.limits.max_simulations = parse_count(flag, next(), 1, 1u << 20);
    } else if (flag == "--max-robots") {
      c.limits.max_robots = parse_count(flag, next(), 1, 1u << 16);
    } else if (flag == "--max-step-s") {
      c.limits.max_step_s = parse_seconds(flag, next());
    } else if (flag == "--max-image-px") {
      c.limits.max_image_px = static_cast<int>(parse_count(flag, next(), 16, 1u << 15));
    } else if (flag == "--max-samples") {
      c.limits.max_samples = parse_count(flag, next(), 1000, 1ull << 40);
    } else if (flag == "--memory-budget-mb") {
      c.limits.memory_budget_mb = parse_count(flag, next(), 1, 1ull << 40);
    } else if (flag == "--max-connections") {
      c.limits.max_connections = parse_count(flag, next(), 1, 1u << 20);
    } else {
      throw std::invalid_argument("unknown option '" + args[i] + "' (see --help)");
    }
  }
  return out;
}

}  // namespace twomr::server
