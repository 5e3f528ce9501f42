#pragma once
// A blocking NDJSON client over a real loopback TCP socket (POSIX, with timeouts) and a fixture
// that runs a twomr::server::Server in this process on a free port.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <arpa/inet.h>
#include <unistd.h>

#include <chrono>
#include <deque>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "twomr/server/server.hpp"

namespace twomr::server::testing {

using nlohmann::json;
using namespace std::chrono_literals;

class TestClient {
 public:
  // Small buffers make a client that does not read (or cannot send) visible to the server soon.
  explicit TestClient(std::uint16_t port, int receive_buffer_bytes = 0, int send_buffer_bytes = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0) throw std::runtime_error("socket");
    if (receive_buffer_bytes > 0) {
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes);
    }
    if (send_buffer_bytes > 0) {
      ::setsockopt(fd_, SOL_SOCKET, SO_SNDBUF, &send_buffer_bytes, sizeof send_buffer_bytes);
    }
    int one = 1;
    ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd_);
      throw std::runtime_error("connect failed");
    }
  }
  ~TestClient() { close(); }
  TestClient(const TestClient&) = delete;
  TestClient& operator=(const TestClient&) = delete;

  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }

  void send_raw(const std::string& bytes) {
    std::size_t sent = 0;
    while (sent < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("send failed");
      sent += static_cast<std::size_t>(n);
    }
  }
  void send_line(const std::string& line) { send_raw(line + "\n"); }

  // The next line within the timeout; nullopt on timeout; throws on EOF.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout = 20s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto newline = buffer_.find('\n'); newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) throw std::runtime_error("connection closed by the server");
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  json read(std::chrono::milliseconds timeout = 20s) {
    auto line = read_line(timeout);
    if (!line) throw std::runtime_error("no message within the timeout");
    return json::parse(*line);
  }

  // True if the server closes the connection within the timeout (data before EOF is discarded).
  bool closed_by_server(std::chrono::milliseconds timeout = 5s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char chunk[65536];
      if (::recv(fd_, chunk, sizeof chunk, 0) <= 0) return true;
    }
    return false;
  }

  json request(const std::string& method, const json& params) {
    json r{{"jsonrpc", "2.0"}, {"id", next_id_++}, {"method", method}};
    if (!params.is_null()) r["params"] = params;
    return r;
  }

  // Sends a request and returns its whole response; notifications seen meanwhile are kept in
  // `notifications`, other responses in `stray`.
  json call(const std::string& method, const json& params = nullptr, std::chrono::milliseconds timeout = 30s) {
    const json req = request(method, params);
    send_line(req.dump());
    return wait_for(req.at("id"), timeout);
  }

  json wait_for(const json& id, std::chrono::milliseconds timeout = 30s) {
    if (auto it = stray.find(id.dump()); it != stray.end()) {
      json r = it->second;
      stray.erase(it);
      return r;
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) throw std::runtime_error("no answer to id " + id.dump());
      json m = read(left);
      if (!m.contains("id")) {
        notifications.push_back(m);
      } else if (m.at("id") == id) {
        return m;
      } else {
        stray[m.at("id").dump()] = m;
      }
    }
  }

  json result(const std::string& method, const json& params = nullptr) {
    json r = call(method, params);
    if (!r.contains("result")) {
      ADD_FAILURE() << method << " " << params.dump() << " -> " << r.dump();
      return json::object();
    }
    return r.at("result");
  }

  json error(const std::string& method, const json& params = nullptr) {
    json r = call(method, params);
    if (!r.contains("error")) {
      ADD_FAILURE() << method << " " << params.dump() << " should fail -> " << r.dump();
      return json::object();
    }
    return r.at("error");
  }

  // Waits for a notification with this method (from the queue or the wire).
  json notification(const std::string& method, std::chrono::milliseconds timeout = 20s) {
    for (auto it = notifications.begin(); it != notifications.end(); ++it) {
      if (it->at("method") == method) {
        json n = *it;
        notifications.erase(it);
        return n;
      }
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) throw std::runtime_error("no " + method + " notification");
      json m = read(left);
      if (!m.contains("id") && m.at("method") == method) return m;
      if (!m.contains("id")) {
        notifications.push_back(m);
      } else {
        stray[m.at("id").dump()] = m;
      }
    }
  }

  std::deque<json> notifications;
  std::map<std::string, json> stray;

 private:
  int fd_ = -1;
  std::string buffer_;
  int next_id_ = 1;
};

inline ServerConfig quiet_config() {
  ServerConfig config;
  config.port = 0;
  config.threads = 2;
  config.log = false;
  return config;
}

class ServerFixture : public ::testing::Test {
 protected:
  void SetUp() override { start(quiet_config()); }
  void TearDown() override {
    if (server) server->stop();
  }
  void start(ServerConfig config) {
    if (server) server->stop();
    server = std::make_unique<Server>(std::move(config));
    server->start();
    port = server->port();
  }
  std::unique_ptr<TestClient> connect() { return std::make_unique<TestClient>(port); }

  std::unique_ptr<Server> server;
  std::uint16_t port = 0;
};

// A robot spec in JSON (newton-euler or bond-graph) with one torque command at t = 0.
inline json robot(const std::string& id, const std::string& model, double t1, double t2, double t3) {
  return json{{"id", id}, {"model", model}, {"commands", json::array({json{{"t", 0}, {"torque", {t1, t2, t3}}}})}};
}

inline std::string sim_of(const json& created) { return created.at("sim").get<std::string>(); }

}  // namespace twomr::server::testing
