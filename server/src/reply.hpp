#pragma once
// The answer to one request. Copies share one state: the first result() or error() answers, later
// calls are ignored, and if every copy is gone unanswered (a job that could not run) the request
// is answered with -32603 so that no client waits for ever. Batches collect their members'
// answers and are sent as one array once the last member is answered.
#include <cstddef>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/protocol/errors.hpp"

namespace twomr::server {

class Session;

class Batch {
 public:
  explicit Batch(std::size_t size) : answers_(size), remaining_(size) {}
  // Stores one member's answer (nullopt for a notification); returns the serialised array once
  // every member is in, or nullopt (also when the batch held only notifications).
  std::optional<std::string> complete(std::size_t slot, std::optional<std::string> answer);

 private:
  std::mutex mutex_;
  std::vector<std::optional<std::string>> answers_;
  std::size_t remaining_;
};

class Reply {
 public:
  Reply(std::shared_ptr<Session> session, std::optional<nlohmann::json> id, std::string method,
        std::shared_ptr<Batch> batch = nullptr, std::size_t slot = 0);

  void result(const nlohmann::json& result) const;
  // A result already serialised as protocol::dump would (protocol's *_text functions).
  void result_text(std::string_view result) const;
  void error(const protocol::RpcError& error) const;
  bool answered() const;
  // Settles the request without an answer: its connection is gone and nobody would read one.
  void abandon() const;

  const std::string& method() const;
  Session& session() const;
  std::weak_ptr<Session> weak_session() const;

 private:
  struct State;
  std::shared_ptr<State> state_;
};

}  // namespace twomr::server
