#pragma once
// JSON-RPC 2.0 envelopes: one line of text in, the requests it holds (or the errors to answer at
// once) out; and the serialisation of results, errors and notifications. Pure: no I/O, no threads.
//
// Rules (JSON-RPC 2.0 plus docs/protocol.md "Transport"):
// - invalid JSON -> -32700 with id null; a valid JSON value that is not a request object (or an
//   empty batch) -> -32600 with id null;
// - a request without an "id" member is a notification: it is executed but never answered, even
//   when it fails (an envelope too broken to tell whether it is one is answered with id null);
// - ids are strings, numbers or null and are echoed exactly; any other id type is -32600, id null;
// - a batch (array) is answered with an array of the answers of its non-notification members, or
//   not at all if it holds only notifications.
// - a number beyond double range (1e400) does not lose the request: it is replaced by a marker
//   object that every field reader rejects as -32602 naming the field (see is_number_overflow).
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/protocol/errors.hpp"

namespace twomr::protocol {

using nlohmann::json;

struct Request {
  std::optional<json> id;  // nullopt: a notification (no "id" member), never answered
  std::string method;
  json params = json::object();  // as sent; an object or array ({} when absent)
  bool is_notification() const { return !id.has_value(); }
};

// A member of a message that is answered at once with an error, without reaching a handler.
struct EnvelopeError {
  json id;  // null unless the member had a valid id
  RpcError error;
};

using Entry = std::variant<Request, EnvelopeError>;

struct Message {
  bool batch = false;          // answer with an array
  std::vector<Entry> entries;  // in the order sent
};

struct EnvelopeLimits {
  std::size_t max_depth = 64;         // nesting of arrays/objects; deeper is -32600 (data "max_depth")
  std::size_t max_batch_size = 1024;  // members of a batch; more is -32600 (data "max_batch_size")
};

// Never throws (except std::bad_alloc).
Message parse_message(std::string_view text, const EnvelopeLimits& limits = {});

// True for the value parse_message puts where the text held a number beyond double range.
bool is_number_overflow(const json& value);

// Serialisation never throws on odd text: invalid UTF-8 is replaced (U+FFFD), not an exception.
std::string dump(const json& value);
std::string serialize_result(const json& id, const json& result);
std::string serialize_error(const json& id, const RpcError& error);
std::string serialize_notification(std::string_view method, const json& params);
// The same envelopes around a result or params already serialised as dump() would (results.hpp's
// *_text functions), for answers too frequent to build as json first.
std::string serialize_result_text(const json& id, std::string_view result);
std::string serialize_notification_text(std::string_view method, std::string_view params);
// The same, also telling where params begins in the line (its "{" for an object), for a writer
// that adds a member to params later (the server's "dropped" count) without knowing the envelope.
std::string serialize_notification_text(std::string_view method, std::string_view params, std::size_t& params_at);
// "[a,b,...]" from already serialised members.
std::string serialize_batch(const std::vector<std::string>& members);

}  // namespace twomr::protocol
