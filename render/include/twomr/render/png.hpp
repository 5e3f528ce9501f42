#pragma once
// PNG encoding into memory and decoding (libpng 1.6). Encoding writes no time stamp or text
// chunk, so the same pixels always give the same bytes.

#include <cstdint>
#include <span>
#include <vector>

namespace twomr::render {

// 8-bit pixels, rows top-down, tightly packed (row stride = width_px * channels).
struct Image {
  int width_px = 0;
  int height_px = 0;
  int channels = 3;  // 3: RGB, 4: RGBA
  std::vector<std::uint8_t> pixels;

  const std::uint8_t* at(int x_px, int y_px) const {
    return pixels.data() + (static_cast<std::size_t>(y_px) * width_px + x_px) * channels;
  }
};

enum class PngFilter {
  adaptive,  // libpng's per-row heuristic over all five filters (its default)
  none,
  sub,
  up,
  paeth,
};

// Defaults from bench_render's sweep on an 800 x 800 picture of 16 trajectories (table in
// docs/rendering.md): the picture is large flat areas and thin strokes, where "none" beats
// libpng's adaptive filtering on both size and time, and levels 1-3 (zlib's fast deflate) take
// about half the time of level 6 for 20% more bytes.
struct PngOptions {
  int compression_level = 3;  // zlib level 0 (store) .. 9
  PngFilter filter = PngFilter::none;
};

// Throws InvalidRequest (bad image shape) or BackendError (libpng failure).
std::vector<std::uint8_t> encode_png(const Image& image, const PngOptions& options = {});

// Decodes any PNG into 8-bit RGB (RGBA when the file has alpha). Throws InvalidRequest ("png")
// on data that is not a valid PNG. Used by tests and by clients of the server.
Image decode_png(std::span<const std::uint8_t> png_bytes);

}  // namespace twomr::render
