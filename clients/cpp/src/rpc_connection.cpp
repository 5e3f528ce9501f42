#include "twomr/clients/rpc_connection.hpp"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <utility>

namespace twomr::clients {
namespace {

using json = nlohmann::json;

std::string ErrnoText(int error_number) { return std::strerror(error_number); }

struct AddrinfoDeleter {
  void operator()(addrinfo* list) const noexcept { freeaddrinfo(list); }
};
using AddrinfoList = std::unique_ptr<addrinfo, AddrinfoDeleter>;

// Milliseconds left before `deadline` for poll(); -1 waits forever.
int PollTimeoutMs(std::optional<std::chrono::steady_clock::time_point> deadline) {
  if (!deadline) return -1;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      *deadline - std::chrono::steady_clock::now());
  if (left.count() <= 0) return 0;
  return left.count() > 1'000'000'000 ? 1'000'000'000 : static_cast<int>(left.count());
}

// Waits for `events` on `fd`; false when the deadline passed first.
bool WaitFor(int fd, short events, std::optional<std::chrono::steady_clock::time_point> deadline) {
  for (;;) {
    pollfd entry{fd, events, 0};
    const int ready = ::poll(&entry, 1, PollTimeoutMs(deadline));
    if (ready > 0) return true;
    if (ready == 0) return false;
    if (errno != EINTR) throw TransportError("poll failed: " + ErrnoText(errno));
  }
}

// A non-blocking connect bounded by the deadline; returns the connected socket or an errno.
SocketHandle ConnectOne(const addrinfo& address,
                        std::optional<std::chrono::steady_clock::time_point> deadline,
                        int& error_number) {
  SocketHandle socket(
      ::socket(address.ai_family, address.ai_socktype | SOCK_CLOEXEC, address.ai_protocol));
  if (!socket.valid()) {
    error_number = errno;
    return {};
  }
  const int flags = ::fcntl(socket.get(), F_GETFL, 0);
  if (flags < 0 || ::fcntl(socket.get(), F_SETFL, flags | O_NONBLOCK) < 0) {
    error_number = errno;
    return {};
  }
  if (::connect(socket.get(), address.ai_addr, address.ai_addrlen) == 0) return socket;
  if (errno != EINPROGRESS) {
    error_number = errno;
    return {};
  }
  if (!WaitFor(socket.get(), POLLOUT, deadline)) {
    error_number = ETIMEDOUT;
    return {};
  }
  int so_error = 0;
  socklen_t length = sizeof so_error;
  if (::getsockopt(socket.get(), SOL_SOCKET, SO_ERROR, &so_error, &length) < 0) {
    error_number = errno;
    return {};
  }
  if (so_error != 0) {
    error_number = so_error;
    return {};
  }
  return socket;
}

}  // namespace

RpcError::RpcError(int code, std::string message, json data)
    : std::runtime_error("JSON-RPC error " + std::to_string(code) + ": " + message),
      code_(code),
      message_(std::move(message)),
      data_(std::move(data)) {}

json RpcError::ToJson() const {
  json error = {{"code", code_}, {"message", message_}};
  if (!data_.is_null()) error["data"] = data_;
  return error;
}

SocketHandle::SocketHandle(SocketHandle&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

SocketHandle& SocketHandle::operator=(SocketHandle&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

SocketHandle::~SocketHandle() {
  if (fd_ >= 0) ::close(fd_);
}

RpcConnection::RpcConnection(const std::string& host, std::uint16_t port,
                             std::chrono::milliseconds timeout)
    : endpoint_(host + ":" + std::to_string(port)), timeout_(timeout) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* raw_list = nullptr;
  const std::string service = std::to_string(port);
  if (const int status = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &raw_list);
      status != 0) {
    throw TransportError("cannot resolve host '" + host + "': " + ::gai_strerror(status));
  }
  const AddrinfoList list(raw_list);

  const auto deadline = DeadlineFromNow();
  int error_number = 0;
  for (const addrinfo* address = list.get(); address != nullptr; address = address->ai_next) {
    socket_ = ConnectOne(*address, deadline, error_number);
    if (socket_.valid()) return;
  }
  std::string message = "cannot connect to " + endpoint_ + ": " + ErrnoText(error_number);
  if (error_number == ECONNREFUSED) message += " (is twomr-server running on that port?)";
  throw TransportError(message);
}

std::optional<RpcConnection::Clock::time_point> RpcConnection::DeadlineFromNow() const {
  if (timeout_.count() <= 0) return std::nullopt;
  return Clock::now() + timeout_;
}

void RpcConnection::SendAll(std::string_view bytes, std::optional<Clock::time_point> deadline) {
  while (!bytes.empty()) {
    // MSG_NOSIGNAL: a server that went away must become an error here, not a SIGPIPE.
    const ssize_t sent = ::send(socket_.get(), bytes.data(), bytes.size(), MSG_NOSIGNAL);
    if (sent > 0) {
      bytes.remove_prefix(static_cast<std::size_t>(sent));
      continue;
    }
    if (sent < 0 && errno == EINTR) continue;
    if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!WaitFor(socket_.get(), POLLOUT, deadline)) {
        throw TransportError("timed out sending to " + endpoint_);
      }
      continue;
    }
    throw TransportError("sending to " + endpoint_ + " failed: " + ErrnoText(errno));
  }
}

std::string RpcConnection::ReadLine(std::optional<Clock::time_point> deadline) {
  std::size_t scanned = 0;
  for (;;) {
    if (const auto newline = buffer_.find('\n', scanned); newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return line;
    }
    scanned = buffer_.size();
    if (buffer_.size() > kMaxResponseBytes) {
      throw TransportError("message from " + endpoint_ + " exceeds " +
                           std::to_string(kMaxResponseBytes) + " bytes");
    }
    if (!WaitFor(socket_.get(), POLLIN, deadline)) {
      std::ostringstream message;
      message << "no answer from " << endpoint_ << " within " << timeout_.count() / 1000.0
              << " s (see --timeout)";
      throw TransportError(message.str());
    }
    char chunk[65536];
    const ssize_t received = ::recv(socket_.get(), chunk, sizeof chunk, 0);
    if (received > 0) {
      buffer_.append(chunk, static_cast<std::size_t>(received));
      continue;
    }
    if (received == 0) throw TransportError("connection closed by " + endpoint_);
    if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
    throw TransportError("receiving from " + endpoint_ + " failed: " + ErrnoText(errno));
  }
}

json RpcConnection::Call(std::string_view method, const std::optional<json>& params) {
  const std::int64_t id = next_id_++;
  json request = {{"jsonrpc", "2.0"}, {"id", id}, {"method", method}};
  if (params) request["params"] = *params;
  const auto deadline = DeadlineFromNow();
  SendAll(request.dump() + "\n", deadline);

  for (;;) {
    const std::string line = ReadLine(deadline);
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    json message;
    try {
      message = json::parse(line);
    } catch (const json::parse_error& error) {
      throw TransportError("server sent a line that is not JSON: " + std::string(error.what()));
    }
    // Notifications carry no id; batch answers (arrays) and other ids belong to someone else.
    if (!message.is_object() || !message.contains("id")) {
      ++skipped_messages_;
      continue;
    }
    const json& message_id = message["id"];
    // With one request outstanding, an error with id null (the server could not read the id, as
    // for an oversized line) can only be the answer to it.
    const bool ours = message_id == json(id) || (message_id.is_null() && message.contains("error"));
    if (!ours) {
      ++skipped_messages_;
      continue;
    }
    if (const auto error = message.find("error"); error != message.end()) {
      if (!error->is_object() || !error->contains("code") ||
          !(*error)["code"].is_number_integer()) {
        throw TransportError("server sent a malformed error object: " + error->dump());
      }
      const json& text = error->contains("message") ? (*error)["message"] : json("");
      throw RpcError((*error)["code"].get<int>(),
                     text.is_string() ? text.get<std::string>() : text.dump(),
                     error->contains("data") ? (*error)["data"] : json());
    }
    if (const auto result = message.find("result"); result != message.end()) return *result;
    throw TransportError("server response has neither result nor error: " + line);
  }
}

std::string ReadTokenFile(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error("cannot read token file '" + path + "'");
  std::string line;
  std::getline(file, line);
  const auto first = line.find_first_not_of(" \t\r\n\f\v");
  if (first == std::string::npos) throw std::runtime_error("token file '" + path + "' is empty");
  const auto last = line.find_last_not_of(" \t\r\n\f\v");
  return line.substr(first, last - first + 1);
}

}  // namespace twomr::clients
