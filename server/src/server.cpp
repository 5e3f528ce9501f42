#include "twomr/server/server.hpp"

#include <csignal>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>

#include "core.hpp"
#include "durability.hpp"
#include "method_table.hpp"
#include "session.hpp"
#include "sim_actor.hpp"
#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::server {

namespace asio = boost::asio;
using asio::ip::tcp;

// Handlers given to core.io hold a plain pointer to the Impl, never a shared_ptr: the io_context
// is a member of the Impl, so a handler left queued in it when stop() halts the I/O threads (an
// aborted accept, the acceptor-closing post) would otherwise own the object that owns it. That
// cycle kept the whole server (the registry and every Simulation in it) alive after ~Server.
// A plain pointer is safe: stop(), which ~Server calls, joins the I/O threads before the Impl
// goes, and handlers never run are destroyed (not invoked) with the io_context.
struct Server::Impl {
  explicit Impl(ServerConfig config) : core(std::move(config)), acceptor(core.io), retry_timer(core.io) {}

  void do_accept();
  void accepted(tcp::socket socket);
  void refuse(tcp::socket socket);

  ServerCore core;
  tcp::acceptor acceptor;
  asio::steady_timer retry_timer;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> work;
  std::vector<std::thread> io_threads;
  std::string address;
  std::uint16_t port = 0;
  std::vector<std::string> restore_report;

  std::mutex state_mutex;
  std::condition_variable state_changed;
  bool started = false;
  bool stop_requested = false;
  bool stopping = false;
  bool stopped = false;
};

void Server::Impl::do_accept() {
  acceptor.async_accept(core.io, [self = this](const boost::system::error_code& ec, tcp::socket socket) {
    if (ec) {
      if (ec == asio::error::operation_aborted || !self->acceptor.is_open()) return;
      // Out of descriptors and the like: say so and try again shortly instead of spinning.
      self->core.log.line(std::string("accept failed: ") + ec.message());
      self->retry_timer.expires_after(std::chrono::milliseconds(100));
      self->retry_timer.async_wait([self](const boost::system::error_code& wait_ec) {
        if (!wait_ec) self->do_accept();
      });
      return;
    }
    self->accepted(std::move(socket));
    self->do_accept();
  });
}

void Server::Impl::accepted(tcp::socket socket) {
  if (core.stopping.load()) return;
  boost::system::error_code ec;
  socket.set_option(tcp::no_delay(true), ec);
  const auto remote = socket.remote_endpoint(ec);
  const std::string peer = ec ? std::string("?") : remote.address().to_string() + ":" + std::to_string(remote.port());
  auto session = core.connections.open(
      [&](std::uint64_t id) { return std::make_shared<Session>(core, std::move(socket), id, peer); });
  if (session) {
    session->start();
  } else {
    core.log.line("refused a connection from " + peer + ": max_connections (" +
                  std::to_string(core.config.limits.max_connections) + ") reached");
    refuse(std::move(socket));
  }
}

void Server::Impl::refuse(tcp::socket socket) {
  auto sock = std::make_shared<tcp::socket>(std::move(socket));
  auto line = std::make_shared<std::string>(
      protocol::serialize_error(nullptr, protocol::limit_exceeded("max_connections",
                                                                  "the server has " +
                                                                      std::to_string(core.config.limits.max_connections) +
                                                                      " connections open")) +
      "\n");
  asio::async_write(*sock, asio::buffer(*line), [sock, line](const boost::system::error_code&, std::size_t) {
    boost::system::error_code ignored;
    sock->shutdown(tcp::socket::shutdown_both, ignored);
    sock->close(ignored);
  });
}

Server::Server(ServerConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
  impl_->core.methods = available_methods();
}

Server::~Server() { stop(); }

void Server::start() {
  Impl& s = *impl_;
  {
    std::lock_guard lock(s.state_mutex);
    if (s.started) return;
    check_exposure(s.core.config);  // before anything listens
    s.started = true;
  }
  // Every simulation of the state directory is back, paused, before anyone can connect.
  s.restore_report = restore_state_dir(s.core);
  for (const std::string& line : s.restore_report) s.core.log.line("state dir: " + line);
  const auto address = asio::ip::make_address(s.core.config.bind);
  const tcp::endpoint endpoint(address, s.core.config.port);
  s.acceptor.open(endpoint.protocol());
  s.acceptor.set_option(tcp::acceptor::reuse_address(true));
  s.acceptor.bind(endpoint);
  s.acceptor.listen(asio::socket_base::max_listen_connections);
  s.port = s.acceptor.local_endpoint().port();
  s.address = (address.is_v6() ? "[" + address.to_string() + "]" : address.to_string()) + ":" + std::to_string(s.port);
  s.work.emplace(s.core.io.get_executor());
  s.do_accept();
  for (std::size_t i = 0; i < std::max<std::size_t>(1, s.core.config.io_threads); ++i) {
    s.io_threads.emplace_back([&s] {
      for (;;) {
        try {
          s.core.io.run();
          return;
        } catch (const std::exception& e) {
          // Handlers catch their own; this is the last line of defence for the process.
          s.core.log.line(std::string("unexpected exception on an I/O thread: ") + e.what());
        }
      }
    });
  }
}

std::uint16_t Server::port() const { return impl_->port; }
const std::vector<std::string>& Server::restore_report() const { return impl_->restore_report; }
std::string Server::address() const { return impl_->address; }
const ServerConfig& Server::config() const { return impl_->core.config; }

void Server::run_until_signal(const std::function<void()>& on_ready) {
  Impl& s = *impl_;
  asio::signal_set signals(s.core.io, SIGINT, SIGTERM);
  signals.async_wait([&s](const boost::system::error_code& ec, int signal_number) {
    if (ec) return;
    s.core.log.line(std::string("stopping on ") + (signal_number == SIGINT ? "SIGINT" : "SIGTERM"));
    std::lock_guard lock(s.state_mutex);
    s.stop_requested = true;
    s.state_changed.notify_all();
  });
  if (on_ready) on_ready();
  {
    std::unique_lock lock(s.state_mutex);
    s.state_changed.wait(lock, [&s] { return s.stop_requested || s.stopping || s.stopped; });
  }
  stop();
  // io threads are joined now: nothing else touches the signal set when it goes.
}

void Server::stop() {
  Impl& s = *impl_;
  {
    std::unique_lock lock(s.state_mutex);
    if (!s.started || s.stopped) return;
    if (s.stopping) {
      s.state_changed.wait(lock, [&s] { return s.stopped; });
      return;
    }
    s.stopping = true;
    s.state_changed.notify_all();
  }
  ServerCore& core = s.core;
  core.stopping.store(true);
  asio::post(core.io, [impl = impl_.get()] {
    boost::system::error_code ignored;
    impl->acceptor.close(ignored);
    impl->retry_timer.cancel();
  });
  // Runs end first, so that their starters get sim.finished before their connections close.
  const auto entries = core.registry.all();
  for (const auto& entry : entries) entry->stop_run();
  const auto runs_deadline = std::chrono::steady_clock::now() + core.config.shutdown_grace;
  for (const auto& entry : entries) {
    while (entry->running() && std::chrono::steady_clock::now() < runs_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  for (const auto& session : core.connections.sessions()) session->shutdown();
  core.connections.wait_until_none(core.config.shutdown_grace);
  for (const auto& session : core.connections.sessions()) session->force_close();
  core.connections.wait_until_none(std::chrono::seconds(2));
  // Every run sees `stopping` and ends; every advancing job gives up at its next piece.
  core.workers.join();
  s.work.reset();
  core.io.stop();
  for (auto& thread : s.io_threads) thread.join();
  s.io_threads.clear();
  // The posted close may not have run before io.stop(); no I/O thread is left to race with now.
  {
    boost::system::error_code ignored;
    s.acceptor.close(ignored);
    s.retry_timer.cancel();
  }
  {
    std::lock_guard lock(s.state_mutex);
    s.stopped = true;
  }
  s.state_changed.notify_all();
}

ServerStats Server::stats() const {
  ServerCore& core = impl_->core;
  ServerStats out;
  out.simulations = core.registry.size();
  std::vector<std::shared_ptr<Session>> sessions;
  const Connections::Counts counts = core.connections.counts(&sessions);
  out.connections = counts.open;
  out.connections_accepted = counts.accepted;
  out.connections_refused = counts.refused;
  out.notifications_dropped = counts.dropped_by_closed;
  out.max_queued_bytes_seen = counts.max_queued_bytes_seen;
  for (const auto& session : sessions) {
    const Outbox& outbox = session->outbox();
    out.queued_bytes += outbox.bytes();
    out.queued_messages += outbox.messages();
    out.notifications_dropped += outbox.dropped_total();
    out.max_queued_bytes_seen = std::max(out.max_queued_bytes_seen, outbox.max_bytes_seen());
  }
  return out;
}

}  // namespace twomr::server
