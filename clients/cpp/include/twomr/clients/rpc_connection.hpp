#pragma once
// One blocking JSON-RPC 2.0 connection to twomr-server over TCP, NDJSON framed (docs/protocol.md "Transport").
//
// Plain POSIX sockets driven by poll(): every wait has a deadline, so a silent server gives a
// clear timeout instead of a hung client. One request is outstanding at a time; lines that are not
// its response (notifications, answers to someone else's ids) are skipped and counted.

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace twomr::clients {

// The server answered with a JSON-RPC error object.
class RpcError : public std::runtime_error {
 public:
  RpcError(int code, std::string message, nlohmann::json data);
  int code() const noexcept { return code_; }
  const std::string& rpc_message() const noexcept { return message_; }
  const nlohmann::json& data() const noexcept { return data_; }  // null when the server sent none
  nlohmann::json ToJson() const;  // the error object as received: {code, message, data?}

 private:
  int code_;
  std::string message_;
  nlohmann::json data_;
};

// Connecting, sending or receiving failed, the peer closed, a deadline passed, or the peer sent
// something that is not JSON-RPC.
class TransportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Owns one socket descriptor; closes it exactly once.
class SocketHandle {
 public:
  SocketHandle() = default;
  explicit SocketHandle(int fd) noexcept : fd_(fd) {}
  SocketHandle(const SocketHandle&) = delete;
  SocketHandle& operator=(const SocketHandle&) = delete;
  SocketHandle(SocketHandle&& other) noexcept;
  SocketHandle& operator=(SocketHandle&& other) noexcept;
  ~SocketHandle();
  int get() const noexcept { return fd_; }
  bool valid() const noexcept { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

class RpcConnection {
 public:
  // `timeout` bounds connecting and each call (zero: wait forever).
  RpcConnection(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout);

  // Sends one request and waits for the response carrying its id. Returns `result`; throws
  // RpcError for an `error` response and TransportError for anything else going wrong.
  // `params` absent: the request carries no `params` member.
  nlohmann::json Call(std::string_view method, const std::optional<nlohmann::json>& params);

  // Lines received while waiting that were not the awaited response (mostly notifications).
  std::size_t skipped_messages() const noexcept { return skipped_messages_; }

  // Responses longer than this are treated as a broken peer rather than buffered without end.
  static constexpr std::size_t kMaxResponseBytes = std::size_t{1} << 30;

 private:
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> DeadlineFromNow() const;
  void SendAll(std::string_view bytes, std::optional<Clock::time_point> deadline);
  std::string ReadLine(std::optional<Clock::time_point> deadline);

  std::string endpoint_;  // "host:port", for messages
  std::chrono::milliseconds timeout_;
  SocketHandle socket_;
  std::string buffer_;  // bytes received past the last complete line
  std::int64_t next_id_ = 1;
  std::size_t skipped_messages_ = 0;
};

// The first line of the file, surrounding white space stripped (the server's rule for
// --token-file).
std::string ReadTokenFile(const std::string& path);

}  // namespace twomr::clients
