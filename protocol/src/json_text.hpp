#pragma once
// Pieces of JSON text appended to a string, byte for byte what dump() of the same value as
// nlohmann::json gives (jsonrpc.hpp: no indent, ensure_ascii off, invalid UTF-8 replaced). They let
// the hot answers (robot states) skip building a json tree, a map node and a malloc per value.
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::protocol::text {

// serializer's number_buffer size; nlohmann's to_chars writes at most 24 of them.
constexpr std::size_t kNumberBytes = 64;

// serializer::dump_float: null for NaN and infinities, else nlohmann's grisu2 formatting (which is
// not always the shortest round trip, so std::to_chars would differ on some values). `at` must have
// kNumberBytes of room.
inline char* put_number(char* at, double value) {
  if (!std::isfinite(value)) {
    std::memcpy(at, "null", 4);
    return at + 4;
  }
  return nlohmann::detail::to_chars(at, at + kNumberBytes, value);
}

// serializer::dump_integer writes plain decimal digits, as std::to_chars does.
template <class Integer>
void append_integer(std::string& out, Integer value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, static_cast<std::size_t>(result.ptr - buffer));
}

// Printable ASCII other than '"' and '\\' is copied by the serializer as it is; anything else
// (escapes, control characters, UTF-8 to validate or replace) goes through nlohmann itself.
inline void append_string(std::string& out, std::string_view value) {
  for (const char c : value) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte > 0x7e || byte == '"' || byte == '\\') {
      out += dump(json(std::string(value)));
      return;
    }
  }
  out += '"';
  out += value;
  out += '"';
}

// A JSON-RPC id (string, number or null), as dump(id).
inline void append_id(std::string& out, const json& id) {
  if (id.is_number_unsigned()) {
    append_integer(out, id.get<json::number_unsigned_t>());
  } else if (id.is_number_integer()) {
    append_integer(out, id.get<json::number_integer_t>());
  } else if (id.is_string()) {
    append_string(out, id.get_ref<const std::string&>());
  } else {
    out += dump(id);
  }
}

// Text gathered on the stack and appended to `out` in pieces of up to a few hundred bytes: a
// std::string append per character or number (a call and a capacity check each) cost as much as
// everything else a state's text takes apart from grisu2. flush() before reading `out`.
class Writer {
 public:
  explicit Writer(std::string& out) : out_(out) {}
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  void put(char c) {
    room(1);
    *at_++ = c;
  }
  void put(std::string_view piece) {
    if (piece.size() > sizeof buffer_ / 2) {
      flush();
      out_ += piece;
      return;
    }
    room(piece.size());
    std::memcpy(at_, piece.data(), piece.size());
    at_ += piece.size();
  }
  void number(double value) {
    room(kNumberBytes);
    at_ = put_number(at_, value);
  }
  void string(std::string_view value) {
    flush();
    append_string(out_, value);
  }
  void flush() {
    out_.append(buffer_, static_cast<std::size_t>(at_ - buffer_));
    at_ = buffer_;
  }

 private:
  void room(std::size_t bytes) {
    if (static_cast<std::size_t>(buffer_ + sizeof buffer_ - at_) < bytes) flush();
  }

  std::string& out_;
  char buffer_[512];
  char* at_ = buffer_;
};

}  // namespace twomr::protocol::text
