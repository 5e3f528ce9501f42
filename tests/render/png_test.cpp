// PNG encoding/decoding: lossless round trips, repeatable bytes, errors that name the field.

#include "twomr/render/png.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "twomr/render/errors.hpp"

namespace twomr::render {
namespace {

Image Gradient(int width, int height, int channels) {
  Image image;
  image.width_px = width;
  image.height_px = height;
  image.channels = channels;
  image.pixels.resize(static_cast<std::size_t>(width) * height * channels);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      std::uint8_t* p = image.pixels.data() + (static_cast<std::size_t>(y) * width + x) * channels;
      p[0] = static_cast<std::uint8_t>(x * 7 + y);
      p[1] = static_cast<std::uint8_t>(y * 13);
      p[2] = static_cast<std::uint8_t>((x ^ y) * 3);
      if (channels == 4) p[3] = static_cast<std::uint8_t>(255 - x);
    }
  }
  return image;
}

TEST(Png, RgbRoundTripIsLosslessAtEveryLevelAndFilter) {
  const Image original = Gradient(61, 37, 3);
  for (int level = 0; level <= 9; level += 3) {
    for (PngFilter filter :
         {PngFilter::adaptive, PngFilter::none, PngFilter::sub, PngFilter::up, PngFilter::paeth}) {
      const auto bytes = encode_png(original, PngOptions{level, filter});
      const Image decoded = decode_png(bytes);
      EXPECT_EQ(decoded.width_px, 61);
      EXPECT_EQ(decoded.height_px, 37);
      EXPECT_EQ(decoded.channels, 3);
      EXPECT_EQ(decoded.pixels, original.pixels) << "level " << level;
    }
  }
}

TEST(Png, RgbaRoundTripKeepsAlpha) {
  const Image original = Gradient(20, 9, 4);
  const Image decoded = decode_png(encode_png(original));
  EXPECT_EQ(decoded.channels, 4);
  EXPECT_EQ(decoded.pixels, original.pixels);
}

TEST(Png, SameImageGivesSameBytes) {
  const Image image = Gradient(100, 50, 3);
  EXPECT_EQ(encode_png(image), encode_png(image));
}

TEST(Png, HigherLevelIsNotLarger) {
  const Image image = Gradient(200, 120, 3);
  EXPECT_LE(encode_png(image, {9, PngFilter::adaptive}).size(),
            encode_png(image, {1, PngFilter::adaptive}).size());
  EXPECT_LT(encode_png(image, {6, PngFilter::adaptive}).size(),
            encode_png(image, {0, PngFilter::none}).size());
}

TEST(Png, BadImagesAreRejectedWithTheirField) {
  Image image = Gradient(4, 4, 3);
  image.pixels.pop_back();
  try {
    encode_png(image);
    FAIL() << "short pixel buffer accepted";
  } catch (const InvalidRequest& e) {
    EXPECT_EQ(e.field(), "pixels");
  }
  Image two_channels = Gradient(4, 4, 3);
  two_channels.channels = 2;
  EXPECT_THROW(encode_png(two_channels), InvalidRequest);
  try {
    encode_png(Gradient(4, 4, 3), PngOptions{10, PngFilter::none});
    FAIL() << "level 10 accepted";
  } catch (const InvalidRequest& e) {
    EXPECT_EQ(e.field(), "compression_level");
  }
}

TEST(Png, GarbageAndTruncatedDataAreInvalidNotCrashes) {
  const std::vector<std::uint8_t> garbage = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  try {
    decode_png(garbage);
    FAIL() << "garbage decoded";
  } catch (const InvalidRequest& e) {
    EXPECT_EQ(e.field(), "png");
  }
  const auto bytes = encode_png(Gradient(50, 50, 3));
  for (std::size_t keep :
       {std::size_t{8}, std::size_t{20}, std::size_t{40}, bytes.size() / 2, bytes.size() - 13}) {
    const std::vector<std::uint8_t> truncated(bytes.begin(), bytes.begin() + keep);
    EXPECT_THROW(decode_png(truncated), InvalidRequest) << "kept " << keep << " bytes";
  }
  std::vector<std::uint8_t> corrupt = bytes;
  corrupt[corrupt.size() / 2] ^= 0x5A;  // breaks the IDAT CRC or the zlib stream
  EXPECT_THROW(decode_png(corrupt), InvalidRequest);
}

}  // namespace
}  // namespace twomr::render
