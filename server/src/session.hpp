#pragma once
// One TCP connection: one reader, one writer (never two writes in flight), kept alive by
// shared_from_this while an operation is pending. The reader splits lines, parses envelopes and
// dispatches; answers arrive from any thread into the Outbox and are written in order. Reading
// pauses while too many requests are in flight or too much output is unsent, so a client that
// never reads holds a bounded amount of server memory.
#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>

#include "outbox.hpp"
#include "twomr/protocol/framing.hpp"
#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::server {

struct ServerCore;
class SimActor;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ServerCore& core, boost::asio::ip::tcp::socket socket, std::uint64_t id, std::string peer);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  void start();
  // Stop reading, end subscriptions, close once every answer is written (server shutdown).
  void shutdown();
  void force_close();

  // Thread-safe output.
  void send_response(std::string line);
  void send_event(std::string line);  // notifications that are never dropped (sim.finished)
  void send_state(const std::string& subscription, std::string line, std::size_t insert_at);
  void request_done();  // every dispatched request calls this once, after its answer is queued

  bool authenticated() const { return authenticated_.load(); }
  void set_authenticated() { authenticated_.store(true); }

  // Subscriptions this connection owns (they end with it). add_subscription returns false when
  // the connection is closed or already holds max_subscriptions.
  bool add_subscription(const std::string& id, std::weak_ptr<SimActor> entry);
  std::weak_ptr<SimActor> take_subscription(const std::string& id);  // expired if not owned
  bool owns_subscription(const std::string& id) const;
  void forget_subscription(const std::string& id);                    // its simulation is gone
  bool is_open() const { return !closed_flag_.load(); }

  std::uint64_t id() const { return id_; }
  const std::string& peer() const { return peer_; }
  ServerCore& core() const { return core_; }
  const Outbox& outbox() const { return outbox_; }
  void log_error(const std::string& method, const protocol::RpcError& error) const;

 private:
  void do_read();
  void on_read(const boost::system::error_code& ec, std::size_t bytes);
  void process_frames();
  void handle_line(std::string&& line);
  bool can_take_more() const;
  void wake_writer();
  void start_write();
  void on_write(const boost::system::error_code& ec);
  void after_progress();  // resume reading or finish closing, on the strand
  void end_subscriptions();
  void close_now(const char* why);

  ServerCore& core_;
  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  boost::asio::ip::tcp::socket socket_;
  const std::uint64_t id_;
  const std::string peer_;

  // Strand only.
  protocol::LineSplitter splitter_;
  std::deque<protocol::Frame> frames_;
  std::array<char, 64 * 1024> read_buffer_{};
  std::string write_buffer_;
  bool reading_ = false;
  bool read_closed_ = false;  // EOF, error or shutdown: no more requests from this client
  bool writing_ = false;
  bool closed_ = false;

  Outbox outbox_;
  std::atomic<std::size_t> in_flight_{0};
  std::atomic<bool> authenticated_{false};
  std::atomic<bool> write_wake_pending_{false};
  std::atomic<bool> closed_flag_{false};

  mutable std::mutex subscriptions_mutex_;
  std::map<std::string, std::weak_ptr<SimActor>> subscriptions_;

  // A client that sends garbage in a loop must not flood the log: at most kErrorsLoggedPerSecond
  // error lines a second per connection, then one line saying how many were left out.
  mutable std::mutex log_mutex_;
  mutable std::int64_t log_second_ = -1;
  mutable std::size_t logged_this_second_ = 0;
  mutable std::size_t suppressed_ = 0;
};

}  // namespace twomr::server
