#pragma once
// Pieces of JSON text appended to a string, byte for byte what dump() of the same value as
// nlohmann::json gives (jsonrpc.hpp: no indent, ensure_ascii off, invalid UTF-8 replaced). They let
// the hot answers (robot states) skip building a json tree, a map node and a malloc per value.
#include <charconv>
#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "twomr/protocol/jsonrpc.hpp"

namespace twomr::protocol::text {

// serializer::dump_float: null for NaN and infinities, else nlohmann's grisu2 formatting (which is
// not always the shortest round trip, so std::to_chars would differ on some values).
inline void append_number(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  char buffer[64];  // serializer's number_buffer size
  const char* end = nlohmann::detail::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, static_cast<std::size_t>(end - buffer));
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

}  // namespace twomr::protocol::text
