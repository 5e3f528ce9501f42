#pragma once
// SHA-256 (FIPS 180-4), for state hashes: a digest that differs whenever one bit of the hashed
// state does, without a cryptography library for this one use.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace twomr::sim::detail {

class Sha256 {
 public:
  Sha256();
  void update(const void* data, std::size_t bytes);
  void update(std::string_view text) { update(text.data(), text.size()); }
  void update_u64(std::uint64_t value);     // little-endian, so the digest is the same on any host
  void update_double(double value);         // its bits
  std::array<std::uint8_t, 32> finish();

 private:
  void block(const std::uint8_t* p);
  std::array<std::uint32_t, 8> h_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t used_ = 0;
  std::uint64_t length_ = 0;
};

std::string to_hex(const std::uint8_t* bytes, std::size_t n);

}  // namespace twomr::sim::detail
