#pragma once
// Base64 (RFC 4648, standard alphabet) decoding of the `png` fields the server sends.

#include <string>
#include <string_view>

namespace twomr::clients {

// Decodes `text` into raw bytes. Padding '=' may be present or absent; any character outside
// the alphabet, misplaced padding or a length that cannot come from an encoder throws
// std::invalid_argument naming the offset at fault.
std::string DecodeBase64(std::string_view text);

// Encodes raw bytes with padding. The client sends no binary data; this exists so the decoder
// can be tested by round trip.
std::string EncodeBase64(std::string_view bytes);

}  // namespace twomr::clients
