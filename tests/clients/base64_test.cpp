#include "twomr/clients/base64.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace twomr::clients {
namespace {

// RFC 4648 section 10 test vectors.
TEST(Base64, DecodesTheRfcVectors) {
  EXPECT_EQ(DecodeBase64(""), "");
  EXPECT_EQ(DecodeBase64("Zg=="), "f");
  EXPECT_EQ(DecodeBase64("Zm8="), "fo");
  EXPECT_EQ(DecodeBase64("Zm9v"), "foo");
  EXPECT_EQ(DecodeBase64("Zm9vYg=="), "foob");
  EXPECT_EQ(DecodeBase64("Zm9vYmE="), "fooba");
  EXPECT_EQ(DecodeBase64("Zm9vYmFy"), "foobar");
}

TEST(Base64, AcceptsMissingPadding) {
  EXPECT_EQ(DecodeBase64("Zg"), "f");
  EXPECT_EQ(DecodeBase64("Zm8"), "fo");
}

TEST(Base64, RoundTripsEveryByteValue) {
  std::string bytes;
  for (int repeat = 0; repeat < 3; ++repeat) {
    for (int value = 0; value < 256; ++value) bytes.push_back(static_cast<char>(value));
    bytes.push_back(static_cast<char>(repeat));  // vary the length modulo 3
  }
  for (std::size_t length = 0; length <= bytes.size(); length += 97) {
    const std::string prefix = bytes.substr(0, length);
    EXPECT_EQ(DecodeBase64(EncodeBase64(prefix)), prefix) << "length " << length;
  }
}

TEST(Base64, DecodesAPngSignature) {
  EXPECT_EQ(DecodeBase64("iVBORw0KGgo="), std::string("\x89PNG\r\n\x1a\n", 8));
}

TEST(Base64, RejectsBadInput) {
  EXPECT_THROW(DecodeBase64("Zm9v!mFy"), std::invalid_argument);  // outside the alphabet
  EXPECT_THROW(DecodeBase64("Zm9vY"), std::invalid_argument);     // 6 dangling bits
  EXPECT_THROW(DecodeBase64("Zg=a"), std::invalid_argument);      // padding inside
  EXPECT_THROW(DecodeBase64("Zg==="), std::invalid_argument);     // too much padding
  EXPECT_THROW(DecodeBase64("Zg="), std::invalid_argument);       // padded to no multiple of 4
  try {
    DecodeBase64("Zm9v\nYmFy");
    FAIL() << "a newline is not base64";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("offset 4"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace twomr::clients
