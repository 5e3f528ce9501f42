#include "twomr/protocol/jsonrpc.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <utility>

#include "json_text.hpp"

namespace twomr::protocol {
namespace {

constexpr const char* kOverflowKey = "twomr:number_overflow";
constexpr std::size_t kMaxOverflowTokens = 64;

struct NumberToken {
  std::size_t begin = 0;
  std::size_t end = 0;
};

struct Prescan {
  bool too_deep = false;
  std::vector<NumberToken> overflowing;
  bool too_many_overflows = false;
};

bool is_number_char(char c) {
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e' || c == 'E';
}

// One pass over the text outside strings: nesting depth (so that no later recursive walk of the
// value, such as a copy or dump, can exhaust the stack) and number tokens beyond double range
// (nlohmann rejects those as a parse error, which would lose the request's id and field).
Prescan prescan(std::string_view text, std::size_t max_depth) {
  Prescan result;
  std::size_t depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        result.too_deep = true;
        return result;
      }
    } else if (c == ']' || c == '}') {
      if (depth > 0) --depth;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      std::size_t end = i;
      bool exponent = false;
      while (end < text.size() && is_number_char(text[end])) {
        exponent = exponent || text[end] == 'e' || text[end] == 'E';
        ++end;
      }
      // Only an exponent or a long mantissa can leave double range; strtod settles it.
      if (exponent || end - i > 15) {
        const std::string token(text.substr(i, end - i));
        errno = 0;
        const double value = std::strtod(token.c_str(), nullptr);
        if (errno == ERANGE && std::isinf(value)) {
          if (result.overflowing.size() == kMaxOverflowTokens) {
            result.too_many_overflows = true;
          } else {
            result.overflowing.push_back({i, end});
          }
        }
      }
      i = end - 1;
    }
  }
  return result;
}

std::string patch_overflows(std::string_view text, const std::vector<NumberToken>& tokens) {
  std::string patched;
  patched.reserve(text.size() + tokens.size() * 48);
  std::size_t at = 0;
  for (const auto& token : tokens) {
    patched.append(text.substr(at, token.begin - at));
    patched.append("{\"").append(kOverflowKey).append("\":\"");
    patched.append(text.substr(token.begin, token.end - token.begin));
    patched.append("\"}");
    at = token.end;
  }
  patched.append(text.substr(at));
  return patched;
}

EnvelopeError envelope_error(json id, ErrorCode code, const std::string& message, json data = nullptr) {
  return EnvelopeError{std::move(id), RpcError(code, message, std::move(data))};
}

bool valid_id(const json& id) { return id.is_string() || id.is_number() || id.is_null(); }

Entry classify(json&& member) {
  if (!member.is_object()) {
    return envelope_error(nullptr, ErrorCode::invalid_request, "a request must be a JSON object");
  }
  std::optional<json> id;
  if (auto it = member.find("id"); it != member.end()) {
    if (!valid_id(*it)) {
      return envelope_error(nullptr, ErrorCode::invalid_request, "id must be a string, a number or null", "id");
    }
    id = std::move(*it);
  }
  const json error_id = id.value_or(nullptr);
  auto version = member.find("jsonrpc");
  if (version == member.end() || !version->is_string() || version->get_ref<const std::string&>() != "2.0") {
    return envelope_error(error_id, ErrorCode::invalid_request, "jsonrpc must be \"2.0\"", "jsonrpc");
  }
  auto method = member.find("method");
  if (method == member.end() || !method->is_string()) {
    return envelope_error(error_id, ErrorCode::invalid_request, "method must be a string", "method");
  }
  Request request;
  request.id = std::move(id);
  request.method = std::move(method->get_ref<std::string&>());
  if (auto params = member.find("params"); params != member.end()) {
    if (!params->is_object() && !params->is_array()) {
      return envelope_error(error_id, ErrorCode::invalid_request, "params must be an object or an array",
                            "params");
    }
    request.params = std::move(*params);
  }
  return request;
}

std::string error_object(const RpcError& error) {
  std::string out = "{\"code\":";
  out += std::to_string(static_cast<int>(error.code()));
  out += ",\"message\":";
  out += dump(json(error.what()));
  if (!error.data().is_null()) {
    out += ",\"data\":";
    out += dump(error.data());
  }
  out += '}';
  return out;
}

}  // namespace

Message parse_message(std::string_view text, const EnvelopeLimits& limits) {
  Message message;
  const Prescan scan = prescan(text, limits.max_depth);
  if (scan.too_deep) {
    message.entries.emplace_back(envelope_error(
        nullptr, ErrorCode::invalid_request,
        "nesting deeper than " + std::to_string(limits.max_depth) + " levels", "max_depth"));
    return message;
  }
  if (scan.too_many_overflows) {
    message.entries.emplace_back(
        envelope_error(nullptr, ErrorCode::parse_error, "too many numbers beyond double range"));
    return message;
  }
  json value;
  try {
    if (scan.overflowing.empty()) {
      value = json::parse(text.begin(), text.end());
    } else {
      const std::string patched = patch_overflows(text, scan.overflowing);
      value = json::parse(patched);
    }
  } catch (const json::parse_error& e) {
    message.entries.emplace_back(envelope_error(nullptr, ErrorCode::parse_error,
                                                std::string("Parse error: ") + e.what(),
                                                json{{"byte", e.byte}}));
    return message;
  } catch (const json::exception& e) {
    message.entries.emplace_back(
        envelope_error(nullptr, ErrorCode::parse_error, std::string("Parse error: ") + e.what()));
    return message;
  }

  if (value.is_array()) {
    if (value.empty()) {
      message.entries.emplace_back(envelope_error(nullptr, ErrorCode::invalid_request, "empty batch"));
      return message;
    }
    if (value.size() > limits.max_batch_size) {
      message.entries.emplace_back(envelope_error(
          nullptr, ErrorCode::invalid_request,
          "batch of more than " + std::to_string(limits.max_batch_size) + " requests", "max_batch_size"));
      return message;
    }
    message.batch = true;
    message.entries.reserve(value.size());
    for (auto& member : value) message.entries.push_back(classify(std::move(member)));
    return message;
  }
  message.entries.push_back(classify(std::move(value)));
  return message;
}

bool is_number_overflow(const json& value) {
  return value.is_object() && value.size() == 1 && value.contains(kOverflowKey);
}

std::string dump(const json& value) { return value.dump(-1, ' ', false, json::error_handler_t::replace); }

namespace {

// {"jsonrpc":"2.0","id":<id>,"<member>":<body>}, body already serialised. text::append_id writes
// dump(id) byte for byte, so the json and the text paths give the same envelopes.
std::string answer_envelope(const json& id, std::string_view member, std::string_view body) {
  std::string out;
  out.reserve(48 + body.size());
  out += "{\"jsonrpc\":\"2.0\",\"id\":";
  text::append_id(out, id);
  out += ",\"";
  out += member;
  out += "\":";
  out += body;
  out += '}';
  return out;
}

}  // namespace

std::string serialize_result(const json& id, const json& result) {
  return answer_envelope(id, "result", dump(result));
}

std::string serialize_error(const json& id, const RpcError& error) {
  return answer_envelope(id, "error", error_object(error));
}

std::string serialize_notification(std::string_view method, const json& params) {
  return serialize_notification_text(method, dump(params));
}

std::string serialize_result_text(const json& id, std::string_view result) {
  return answer_envelope(id, "result", result);
}

std::string serialize_notification_text(std::string_view method, std::string_view params) {
  std::size_t params_at = 0;
  return serialize_notification_text(method, params, params_at);
}

std::string serialize_notification_text(std::string_view method, std::string_view params, std::size_t& params_at) {
  std::string out;
  out.reserve(48 + method.size() + params.size());
  out += "{\"jsonrpc\":\"2.0\",\"method\":";
  text::append_string(out, method);
  out += ",\"params\":";
  params_at = out.size();
  out += params;
  out += '}';
  return out;
}

std::string serialize_batch(const std::vector<std::string>& members) {
  std::size_t size = 2;
  for (const auto& m : members) size += m.size() + 1;
  std::string out;
  out.reserve(size);
  out += '[';
  for (std::size_t i = 0; i < members.size(); ++i) {
    if (i) out += ',';
    out += members[i];
  }
  out += ']';
  return out;
}

}  // namespace twomr::protocol
