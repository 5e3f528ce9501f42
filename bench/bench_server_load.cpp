// Load client for twomr-server on loopback (docs/performance.md "Server"). Raw POSIX sockets and
// poll(2), one thread, so that the client costs little of the two cores it shares with the server.
//
//   bench_server_load --port P latency    [--requests N]
//       one connection, one sim.state in flight at a time: round-trip p50 / p99 / p99.9
//   bench_server_load --port P throughput [--clients 32] [--pipeline 16] [--seconds 5]
//       C connections, each keeping W sim.state requests in flight on one shared simulation
//   bench_server_load --port P step       [--sims 64] [--pipeline 4] [--seconds 5] [--dt 0.01]
//       one connection per simulation (one robot each, circle torques), W sim.step in flight each
//
// Every answer is checked: it must be a result (not an error) for the id that was sent, in the
// order sent (answers on one simulation keep arrival order, docs/protocol.md "Ordering"). Prints one JSON object.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct Options {
  std::string host = "127.0.0.1";
  int port = 7878;
  std::string mode;
  long requests = 20000;
  int clients = 32;
  int pipeline = 16;
  double seconds = 5.0;
  int sims = 64;
  double dt_s = 0.01;
};

[[noreturn]] void usage() {
  std::fprintf(stderr,
               "usage: bench_server_load [--host H] --port P (latency [--requests N] | throughput [--clients C]"
               " [--pipeline W] [--seconds S] | step [--sims N] [--pipeline W] [--seconds S] [--dt DT])\n");
  std::exit(2);
}

// One socket, owned; answers are split into lines as they arrive.
class Connection {
 public:
  Connection(const std::string& host, int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "socket");
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::inet_pton(AF_INET, host.c_str(), &address.sin_addr) != 1) throw std::runtime_error("bad host " + host);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
      const int error = errno;
      ::close(fd_);
      throw std::system_error(error, std::generic_category(), "connect");
    }
    const int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }
  ~Connection() {
    if (fd_ >= 0) ::close(fd_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  Connection(Connection&& other) noexcept
      : fd_(std::exchange(other.fd_, -1)), in_(std::move(other.in_)), out_(std::move(other.out_)) {}

  int fd() const { return fd_; }
  void queue(std::string_view line) {
    out_.append(line);
    out_.push_back('\n');
  }
  bool wants_write() const { return !out_.empty(); }
  // Writes what the socket takes now.
  void flush_some() {
    while (!out_.empty()) {
      const ssize_t n = ::send(fd_, out_.data(), out_.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return;
        if (errno == EINTR) continue;
        throw std::system_error(errno, std::generic_category(), "send");
      }
      out_.erase(0, static_cast<std::size_t>(n));
    }
  }
  void flush_all() {
    while (wants_write()) {
      flush_some();
      if (wants_write()) {
        pollfd p{fd_, POLLOUT, 0};
        ::poll(&p, 1, 1000);
      }
    }
  }
  // Reads what is there; appends complete lines to `lines`. Returns false on end of stream.
  bool read_some(std::vector<std::string>& lines) {
    char buffer[1 << 16];
    const ssize_t n = ::recv(fd_, buffer, sizeof buffer, MSG_DONTWAIT);
    if (n == 0) return false;
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return true;
      throw std::system_error(errno, std::generic_category(), "recv");
    }
    in_.append(buffer, static_cast<std::size_t>(n));
    std::size_t start = 0;
    for (std::size_t nl; (nl = in_.find('\n', start)) != std::string::npos; start = nl + 1) {
      lines.emplace_back(in_, start, nl - start);
    }
    in_.erase(0, start);
    return true;
  }
  // Blocking: the next line.
  std::string read_line() {
    std::vector<std::string> lines;
    while (lines.empty()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10000) <= 0) throw std::runtime_error("no answer within 10 s");
      if (!read_some(lines)) throw std::runtime_error("server closed the connection");
    }
    if (lines.size() > 1) throw std::runtime_error("unexpected extra answers");
    return lines.front();
  }
  std::string call(const std::string& request) {
    queue(request);
    flush_all();
    return read_line();
  }

 private:
  int fd_ = -1;
  std::string in_;
  std::string out_;
};

// The first integer-valued "id" member in an answer line: the request id the server echoes (robot
// ids inside results are strings, so they are skipped); -1 if none.
long answer_id(std::string_view line) {
  for (std::size_t at = line.find("\"id\":"); at != std::string_view::npos; at = line.find("\"id\":", at + 1)) {
    std::size_t i = at + 5;
    while (i < line.size() && line[i] == ' ') ++i;
    long value = 0;
    bool digits = false;
    for (; i < line.size() && line[i] >= '0' && line[i] <= '9'; ++i, digits = true) value = value * 10 + (line[i] - '0');
    if (digits) return value;
  }
  return -1;
}

bool is_result(std::string_view line) { return line.find("\"result\"") != std::string_view::npos; }

// The string value of "sim" in a sim.create answer.
std::string sim_id(const std::string& answer) {
  const std::size_t at = answer.find("\"sim\":");
  if (at == std::string::npos || !is_result(answer)) throw std::runtime_error("sim.create failed: " + answer);
  const std::size_t open = answer.find('"', at + 6), close = answer.find('"', open + 1);
  return answer.substr(open + 1, close - open - 1);
}

std::string create_sim(Connection& c, const std::string& name) {
  return sim_id(c.call(R"({"jsonrpc":"2.0","id":0,"method":"sim.create","params":{"name":")" + name +
                       R"(","robots":[{"id":"r1","commands":[{"t":0,"torque":[0,1,1]}]}]}})"));
}

void destroy_sim(Connection& c, const std::string& sim) {
  c.call(R"({"jsonrpc":"2.0","id":0,"method":"sim.destroy","params":{"sim":")" + sim + R"("}})");
}

double percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const auto k = static_cast<std::size_t>(p * static_cast<double>(values.size() - 1) + 0.5);
  return values[std::min(k, values.size() - 1)];
}

int run_latency(const Options& o) {
  Connection c(o.host, o.port);
  const std::string sim = create_sim(c, "bench-latency");
  c.call(R"({"jsonrpc":"2.0","id":0,"method":"sim.step","params":{"sim":")" + sim + R"(","dt":0.5}})");
  const std::string prefix = R"({"jsonrpc":"2.0","method":"sim.state","params":{"sim":")" + sim + R"("},"id":)";
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(o.requests));
  long errors = 0, bytes = 0;
  // The first 1 % warm caches and the server's allocator; they are not counted.
  const long warmup = o.requests / 100;
  const auto start = Clock::now();
  for (long i = 0; i < o.requests + warmup; ++i) {
    const auto t0 = Clock::now();
    const std::string answer = c.call(prefix + std::to_string(i + 1) + "}");
    const auto t1 = Clock::now();
    if (!is_result(answer) || answer_id(answer) != i + 1) ++errors;
    bytes += static_cast<long>(answer.size());
    if (i >= warmup) rtt_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  destroy_sim(c, sim);
  std::printf(
      "{\"mode\": \"latency\", \"requests\": %zu, \"errors\": %ld, \"p50_us\": %.1f, \"p90_us\": %.1f, "
      "\"p99_us\": %.1f, \"p999_us\": %.1f, \"max_us\": %.1f, \"requests_per_s\": %.0f, \"answer_bytes\": %ld}\n",
      rtt_us.size(), errors, percentile(rtt_us, 0.50), percentile(rtt_us, 0.90), percentile(rtt_us, 0.99),
      percentile(rtt_us, 0.999), percentile(rtt_us, 1.0), static_cast<double>(o.requests + warmup) / wall_s,
      bytes / std::max<long>(1, o.requests + warmup));
  return errors == 0 ? 0 : 1;
}

// Keeps `pipeline` requests in flight on every connection for `seconds`; request(i, k) is the
// k-th request text (without id) of connection i. Answers must come back in order.
struct PipelineResult {
  long answers = 0;
  long errors = 0;
  double wall_s = 0;
};

template <class MakeRequest>
PipelineResult run_pipelined(std::vector<Connection>& connections, int pipeline, double seconds,
                             MakeRequest make_request, std::string* first_error) {
  const std::size_t n = connections.size();
  std::vector<long> next_id(n, 1), expected_id(n, 1);
  PipelineResult result;
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < pipeline; ++k) connections[i].queue(make_request(i, next_id[i]++));
    connections[i].flush_some();
  }
  std::vector<pollfd> polls(n);
  std::vector<std::string> lines;
  const auto start = Clock::now();
  const auto stop_at = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  bool sending = true;
  long in_flight = static_cast<long>(n) * pipeline;
  while (in_flight > 0) {
    if (sending && Clock::now() >= stop_at) sending = false;
    for (std::size_t i = 0; i < n; ++i) {
      polls[i] = {connections[i].fd(), static_cast<short>(POLLIN | (connections[i].wants_write() ? POLLOUT : 0)), 0};
    }
    if (::poll(polls.data(), n, 10000) <= 0) throw std::runtime_error("no answer within 10 s");
    for (std::size_t i = 0; i < n; ++i) {
      if (polls[i].revents & POLLOUT) connections[i].flush_some();
      if (!(polls[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      lines.clear();
      if (!connections[i].read_some(lines)) throw std::runtime_error("server closed a connection");
      for (const std::string& line : lines) {  // no subscriptions: every line is an answer
        --in_flight;
        ++result.answers;
        if (!is_result(line) || answer_id(line) != expected_id[i]) {
          if (result.errors++ == 0 && first_error != nullptr) *first_error = line.substr(0, 300);
        }
        ++expected_id[i];
        if (sending) {
          connections[i].queue(make_request(i, next_id[i]++));
          ++in_flight;
        }
      }
      connections[i].flush_some();
    }
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  return result;
}

int run_throughput(const Options& o) {
  Connection control(o.host, o.port);
  const std::string sim = create_sim(control, "bench-throughput");
  control.call(R"({"jsonrpc":"2.0","id":0,"method":"sim.step","params":{"sim":")" + sim + R"(","dt":0.5}})");
  std::vector<Connection> connections;
  for (int i = 0; i < o.clients; ++i) connections.emplace_back(o.host, o.port);
  const std::string prefix = R"({"jsonrpc":"2.0","method":"sim.state","params":{"sim":")" + sim + R"("},"id":)";
  std::string first_error;
  const PipelineResult r = run_pipelined(
      connections, o.pipeline, o.seconds, [&](std::size_t, long id) { return prefix + std::to_string(id) + "}"; },
      &first_error);
  destroy_sim(control, sim);
  std::printf(
      "{\"mode\": \"throughput\", \"clients\": %d, \"pipeline\": %d, \"answers\": %ld, \"errors\": %ld, "
      "\"seconds\": %.3f, \"requests_per_s\": %.0f, \"first_error\": \"%s\"}\n",
      o.clients, o.pipeline, r.answers, r.errors, r.wall_s, static_cast<double>(r.answers) / r.wall_s,
      r.errors ? "see stderr" : "");
  if (r.errors) std::fprintf(stderr, "first bad answer: %s\n", first_error.c_str());
  return r.errors == 0 ? 0 : 1;
}

int run_step(const Options& o) {
  std::vector<Connection> connections;
  std::vector<std::string> sims;
  for (int i = 0; i < o.sims; ++i) {
    connections.emplace_back(o.host, o.port);
    sims.push_back(create_sim(connections.back(), "bench-step-" + std::to_string(i)));
  }
  std::vector<std::string> prefixes;
  char dt[32];
  std::snprintf(dt, sizeof dt, "%.17g", o.dt_s);
  for (const std::string& sim : sims) {
    prefixes.push_back(R"({"jsonrpc":"2.0","method":"sim.step","params":{"sim":")" + sim + R"(","dt":)" + dt + R"(},"id":)");
  }
  std::string first_error;
  const PipelineResult r = run_pipelined(
      connections, o.pipeline, o.seconds,
      [&](std::size_t i, long id) { return prefixes[i] + std::to_string(id) + "}"; }, &first_error);
  for (std::size_t i = 0; i < sims.size(); ++i) destroy_sim(connections[i], sims[i]);
  const double steps_per_s = static_cast<double>(r.answers) / r.wall_s;
  std::printf(
      "{\"mode\": \"step\", \"sims\": %d, \"pipeline\": %d, \"dt_s\": %g, \"answers\": %ld, \"errors\": %ld, "
      "\"seconds\": %.3f, \"steps_per_s\": %.0f, \"sim_s_per_s\": %.1f}\n",
      o.sims, o.pipeline, o.dt_s, r.answers, r.errors, r.wall_s, steps_per_s, steps_per_s * o.dt_s);
  if (r.errors) std::fprintf(stderr, "first bad answer: %s\n", first_error.c_str());
  return r.errors == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage();
      return argv[++i];
    };
    if (arg == "--host") o.host = value();
    else if (arg == "--port") o.port = std::stoi(value());
    else if (arg == "--requests") o.requests = std::stol(value());
    else if (arg == "--clients") o.clients = std::stoi(value());
    else if (arg == "--pipeline") o.pipeline = std::stoi(value());
    else if (arg == "--seconds") o.seconds = std::stod(value());
    else if (arg == "--sims") o.sims = std::stoi(value());
    else if (arg == "--dt") o.dt_s = std::stod(value());
    else if (arg == "latency" || arg == "throughput" || arg == "step") o.mode = arg;
    else usage();
  }
  if (o.requests < 1 || o.clients < 1 || o.pipeline < 1 || o.sims < 1 || !(o.seconds > 0) || !(o.dt_s > 0)) usage();
  try {
    if (o.mode == "latency") return run_latency(o);
    if (o.mode == "throughput") return run_throughput(o);
    if (o.mode == "step") return run_step(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_server_load: %s\n", e.what());
    return 1;
  }
  usage();
}
