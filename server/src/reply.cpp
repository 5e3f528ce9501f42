#include "reply.hpp"

#include <atomic>

#include "session.hpp"
#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::server {

using protocol::ErrorCode;
using protocol::RpcError;

std::optional<std::string> Batch::complete(std::size_t slot, std::optional<std::string> answer) {
  std::lock_guard lock(mutex_);
  answers_.at(slot) = std::move(answer);
  if (--remaining_ > 0) return std::nullopt;
  std::vector<std::string> members;
  for (auto& a : answers_) {
    if (a) members.push_back(std::move(*a));
  }
  if (members.empty()) return std::nullopt;  // only notifications: no answer at all
  return protocol::serialize_batch(members);
}

struct Reply::State {
  std::shared_ptr<Session> session;
  std::optional<nlohmann::json> id;
  std::string method;
  std::shared_ptr<Batch> batch;
  std::size_t slot = 0;
  std::atomic<bool> answered{false};

  void deliver(std::optional<std::string> line) {
    if (batch) {
      if (auto all = batch->complete(slot, std::move(line))) session->send_response(std::move(*all));
    } else if (line) {
      session->send_response(std::move(*line));
    }
    session->request_done();
  }

  ~State() {
    if (!answered.exchange(true)) {
      const RpcError error(ErrorCode::internal_error, "the request was dropped before it could be answered");
      session->log_error(method, error);
      deliver(id ? std::optional<std::string>(protocol::serialize_error(*id, error)) : std::nullopt);
    }
  }
};

Reply::Reply(std::shared_ptr<Session> session, std::optional<nlohmann::json> id, std::string method,
             std::shared_ptr<Batch> batch, std::size_t slot)
    : state_(std::make_shared<State>()) {
  state_->session = std::move(session);
  state_->id = std::move(id);
  state_->method = std::move(method);
  state_->batch = std::move(batch);
  state_->slot = slot;
}

void Reply::result(const nlohmann::json& result) const {
  if (!state_ || state_->answered.exchange(true)) return;
  // Serialised here, on the thread that computed the result (a worker for simulation work).
  state_->deliver(state_->id ? std::optional<std::string>(protocol::serialize_result(*state_->id, result))
                             : std::nullopt);
}

void Reply::result_text(std::string_view result) const {
  if (!state_ || state_->answered.exchange(true)) return;
  state_->deliver(state_->id ? std::optional<std::string>(protocol::serialize_result_text(*state_->id, result))
                             : std::nullopt);
}

void Reply::error(const RpcError& error) const {
  if (!state_ || state_->answered.exchange(true)) return;
  state_->session->log_error(state_->method, error);
  state_->deliver(state_->id ? std::optional<std::string>(protocol::serialize_error(*state_->id, error))
                             : std::nullopt);
}

void Reply::abandon() const {
  if (!state_ || state_->answered.exchange(true)) return;
  state_->deliver(std::nullopt);
}

bool Reply::answered() const { return !state_ || state_->answered.load(); }
const std::string& Reply::method() const { return state_->method; }
Session& Reply::session() const { return *state_->session; }
std::weak_ptr<Session> Reply::weak_session() const { return state_->session; }

}  // namespace twomr::server
