#include "session.hpp"

#include <chrono>

#include <boost/asio/bind_executor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>

#include "core.hpp"
#include "method_table.hpp"
#include "reply.hpp"
#include "sim_actor.hpp"
#include "sim_methods.hpp"

namespace twomr::server {

namespace asio = boost::asio;
using protocol::ErrorCode;
using protocol::RpcError;

namespace {
constexpr std::size_t kWriteChunkBytes = 256 * 1024;
}

Session::Session(ServerCore& core, asio::ip::tcp::socket socket, std::uint64_t id, std::string peer)
    : core_(core),
      strand_(asio::make_strand(core.io)),
      socket_(std::move(socket)),
      id_(id),
      peer_(std::move(peer)),
      splitter_(core.config.limits.max_message_bytes),
      outbox_(core.config.subscription_buffer) {}

Session::~Session() = default;

void Session::start() {
  core_.log.line("conn " + std::to_string(id_) + " open from " + peer_);
  asio::post(strand_, [self = shared_from_this()] { self->do_read(); });
}

bool Session::can_take_more() const {
  return in_flight_.load() < core_.config.max_pending_requests && outbox_.bytes() < core_.config.max_queued_bytes;
}

void Session::do_read() {
  if (reading_ || read_closed_ || closed_) return;
  if (!frames_.empty() || !can_take_more()) return;  // after_progress() resumes
  reading_ = true;
  socket_.async_read_some(asio::buffer(read_buffer_),
                          asio::bind_executor(strand_, [self = shared_from_this()](const boost::system::error_code& ec,
                                                                                   std::size_t bytes) {
                            self->on_read(ec, bytes);
                          }));
}

void Session::on_read(const boost::system::error_code& ec, std::size_t bytes) {
  reading_ = false;
  if (closed_) return;
  if (ec) {
    if (ec == asio::error::eof || ec == asio::error::operation_aborted || read_closed_) {
      // The client finished sending (or the server stops): answer what is in flight, then close.
      read_closed_ = true;
      end_subscriptions();
      after_progress();
    } else {
      close_now(("read failed: " + ec.message()).c_str());
    }
    return;
  }
  std::vector<protocol::Frame> frames;
  splitter_.feed(std::string_view(read_buffer_.data(), bytes), frames);
  for (auto& frame : frames) frames_.push_back(std::move(frame));
  process_frames();
  do_read();
}

void Session::process_frames() {
  while (!frames_.empty() && !closed_ && !read_closed_ && can_take_more()) {
    protocol::Frame frame = std::move(frames_.front());
    frames_.pop_front();
    if (frame.kind == protocol::Frame::Kind::oversize) {
      in_flight_.fetch_add(1);
      Reply(shared_from_this(), nlohmann::json(nullptr), "(oversize line)")
          .error(RpcError(ErrorCode::invalid_request,
                          "message longer than max_message_bytes (" +
                              std::to_string(core_.config.limits.max_message_bytes) + " bytes): discarded",
                          "max_message_bytes"));
    } else {
      handle_line(std::move(frame.text));
    }
  }
}

void Session::handle_line(std::string&& line) {
  protocol::Message message = protocol::parse_message(line);
  line = std::string();  // the text can be 8 MiB; the parsed value is all that is needed now
  std::shared_ptr<Batch> batch;
  if (message.batch) batch = std::make_shared<Batch>(message.entries.size());
  auto self = shared_from_this();
  for (std::size_t i = 0; i < message.entries.size(); ++i) {
    in_flight_.fetch_add(1);
    auto& entry = message.entries[i];
    if (auto* error = std::get_if<protocol::EnvelopeError>(&entry)) {
      // Envelope errors are answered even without an id: the member could not be told apart
      // from a request.
      Reply(self, error->id, "(invalid request)", batch, i).error(error->error);
    } else {
      auto& request = std::get<protocol::Request>(entry);
      std::string method = request.method.size() > 64 ? request.method.substr(0, 64) + "..." : request.method;
      Reply reply(self, request.id, std::move(method), batch, i);
      dispatch(*this, std::move(request), std::move(reply));
    }
  }
}

void Session::send_response(std::string line) {
  if (closed_flag_.load()) return;
  outbox_.push(std::move(line));
  wake_writer();
}

void Session::send_event(std::string line) { send_response(std::move(line)); }

void Session::send_state(const std::string& subscription, std::string line, std::size_t insert_at) {
  if (closed_flag_.load()) return;
  {
    std::lock_guard lock(subscriptions_mutex_);
    if (!subscriptions_.count(subscription)) return;  // unsubscribed meanwhile
  }
  outbox_.push_droppable(subscription, std::move(line), insert_at);
  wake_writer();
}

void Session::request_done() {
  in_flight_.fetch_sub(1);
  asio::post(strand_, [self = shared_from_this()] { self->after_progress(); });
}

void Session::wake_writer() {
  if (write_wake_pending_.exchange(true)) return;
  asio::post(strand_, [self = shared_from_this()] {
    self->write_wake_pending_.store(false);
    self->start_write();
  });
}

void Session::start_write() {
  if (writing_ || closed_) return;
  write_buffer_.clear();
  if (!outbox_.pop(write_buffer_, kWriteChunkBytes)) {
    after_progress();
    return;
  }
  writing_ = true;
  asio::async_write(socket_, asio::buffer(write_buffer_),
                    asio::bind_executor(strand_, [self = shared_from_this()](const boost::system::error_code& ec,
                                                                             std::size_t) { self->on_write(ec); }));
}

void Session::on_write(const boost::system::error_code& ec) {
  writing_ = false;
  if (ec) {
    close_now(("write failed: " + ec.message()).c_str());
    return;
  }
  if (write_buffer_.capacity() > 4 * kWriteChunkBytes) write_buffer_ = std::string();  // after a huge answer
  start_write();
}

void Session::after_progress() {
  if (closed_) return;
  if (read_closed_) {
    if (in_flight_.load() == 0 && !writing_ && outbox_.messages() == 0) close_now("closed");
    return;
  }
  process_frames();
  do_read();
}

void Session::shutdown() {
  asio::post(strand_, [self = shared_from_this()] {
    if (self->closed_) return;
    self->read_closed_ = true;
    self->frames_.clear();
    boost::system::error_code ignored;
    self->socket_.shutdown(asio::ip::tcp::socket::shutdown_receive, ignored);
    self->end_subscriptions();
    self->after_progress();
  });
}

void Session::force_close() {
  asio::post(strand_, [self = shared_from_this()] { self->close_now("server stopped"); });
}

void Session::close_now(const char* why) {
  if (closed_) return;
  closed_ = true;
  closed_flag_.store(true);
  boost::system::error_code ignored;
  socket_.shutdown(asio::ip::tcp::socket::shutdown_both, ignored);
  socket_.close(ignored);
  frames_.clear();
  end_subscriptions();
  core_.log.line("conn " + std::to_string(id_) + " closed (" + why + ")");
  core_.connections.closed(id_, outbox_.dropped_total(), outbox_.max_bytes_seen());
}

bool Session::add_subscription(const std::string& id, std::weak_ptr<SimActor> entry) {
  std::lock_guard lock(subscriptions_mutex_);
  if (closed_flag_.load() || subscriptions_.size() >= core_.config.max_subscriptions) return false;
  subscriptions_[id] = std::move(entry);
  return true;
}

std::weak_ptr<SimActor> Session::take_subscription(const std::string& id) {
  std::weak_ptr<SimActor> entry;
  {
    std::lock_guard lock(subscriptions_mutex_);
    auto it = subscriptions_.find(id);
    if (it == subscriptions_.end()) return entry;
    entry = it->second;
    subscriptions_.erase(it);
  }
  outbox_.forget(id);
  return entry;
}

bool Session::owns_subscription(const std::string& id) const {
  std::lock_guard lock(subscriptions_mutex_);
  return subscriptions_.count(id) > 0;
}

void Session::forget_subscription(const std::string& id) {
  {
    std::lock_guard lock(subscriptions_mutex_);
    subscriptions_.erase(id);
  }
  outbox_.forget(id);
}

void Session::end_subscriptions() {
  std::map<std::string, std::weak_ptr<SimActor>> ended;
  {
    std::lock_guard lock(subscriptions_mutex_);
    ended.swap(subscriptions_);
  }
  for (auto& [id, weak] : ended) {
    outbox_.forget(id);
    if (auto actor = weak.lock()) sim_methods::unsubscribe(*actor, id);
  }
}

void Session::log_error(const std::string& method, const RpcError& error) const {
  constexpr std::size_t kErrorsLoggedPerSecond = 20;
  const std::int64_t second =
      std::chrono::duration_cast<std::chrono::seconds>(core_.clock->now().time_since_epoch()).count();
  std::size_t suppressed = 0;
  {
    std::lock_guard lock(log_mutex_);
    if (second != log_second_) {
      suppressed = suppressed_;
      suppressed_ = 0;
      log_second_ = second;
      logged_this_second_ = 0;
    }
    if (logged_this_second_ >= kErrorsLoggedPerSecond) {
      ++suppressed_;
      return;
    }
    ++logged_this_second_;
  }
  if (suppressed > 0) {
    core_.log.line("conn " + std::to_string(id_) + ": " + std::to_string(suppressed) + " more errors not logged");
  }
  std::string line = "conn " + std::to_string(id_) + " " + method + ": error " +
                     std::to_string(static_cast<int>(error.code())) + " " + error.what();
  if (error.data().is_string()) line += " [" + error.data().get<std::string>() + "]";
  core_.log.line(line);
}

}  // namespace twomr::server
