// PNG encoding to memory and decoding with libpng 1.6.
//
// libpng reports errors by longjmp from its error callback. A longjmp must not cross a C++ frame
// with live destructors, so each setjmp sits in a function (WriteRows, ReadRows) whose own locals
// are trivial; every owned object (the png_struct/png_info owners, the output vector, the row
// pointers) lives in the caller. Callbacks that could throw (vector growth) catch and turn the
// exception into png_error, which longjmps back to that setjmp.

#include "twomr/render/png.hpp"

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstring>
#include <string>

#include "twomr/render/errors.hpp"

namespace twomr::render {
namespace {

// Holds the last libpng error message for the handle's user.
struct PngErrorSink {
  char message[256] = {0};
};

void OnPngError(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  if (sink != nullptr) {
    std::strncpy(sink->message, message != nullptr ? message : "libpng error",
                 sizeof(sink->message) - 1);
  }
  png_longjmp(png, 1);
}

void OnPngWarning(png_structp, png_const_charp) {}  // warnings do not change the pixels

// The one owner of a png_struct and its png_info, for writing.
class PngWriteHandle {
 public:
  explicit PngWriteHandle(PngErrorSink* sink) {
    png_ = png_create_write_struct(PNG_LIBPNG_VER_STRING, sink, OnPngError, OnPngWarning);
    if (png_ == nullptr) throw BackendError("png", "png_create_write_struct failed");
    info_ = png_create_info_struct(png_);
    if (info_ == nullptr) {
      png_destroy_write_struct(&png_, nullptr);
      throw BackendError("png", "png_create_info_struct failed");
    }
  }
  ~PngWriteHandle() { png_destroy_write_struct(&png_, &info_); }
  PngWriteHandle(const PngWriteHandle&) = delete;
  PngWriteHandle& operator=(const PngWriteHandle&) = delete;
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

// The one owner of a png_struct and its png_info, for reading.
class PngReadHandle {
 public:
  explicit PngReadHandle(PngErrorSink* sink) {
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, sink, OnPngError, OnPngWarning);
    if (png_ == nullptr) throw BackendError("png", "png_create_read_struct failed");
    info_ = png_create_info_struct(png_);
    if (info_ == nullptr) {
      png_destroy_read_struct(&png_, nullptr, nullptr);
      throw BackendError("png", "png_create_info_struct failed");
    }
  }
  ~PngReadHandle() { png_destroy_read_struct(&png_, &info_, nullptr); }
  PngReadHandle(const PngReadHandle&) = delete;
  PngReadHandle& operator=(const PngReadHandle&) = delete;
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

void AppendToVector(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
  try {
    out->insert(out->end(), data, data + length);
  } catch (...) {
    png_error(png, "out of memory while writing PNG");
  }
}

void FlushNothing(png_structp) {}

int FilterFlags(PngFilter filter) {
  switch (filter) {
    case PngFilter::adaptive:
      return PNG_ALL_FILTERS;
    case PngFilter::none:
      return PNG_FILTER_NONE;
    case PngFilter::sub:
      return PNG_FILTER_SUB;
    case PngFilter::up:
      return PNG_FILTER_UP;
    case PngFilter::paeth:
      return PNG_FILTER_PAETH;
  }
  return PNG_ALL_FILTERS;
}

// Returns false after a libpng error (message in the sink). No non-trivial locals: see the top.
bool WriteRows(png_structp png, png_infop info, const Image& image, int level, int filter_flags,
               png_bytepp rows, std::vector<std::uint8_t>* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, AppendToVector, FlushNothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width_px),
               static_cast<png_uint_32>(image.height_px), 8,
               image.channels == 4 ? PNG_COLOR_TYPE_RGB_ALPHA : PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, level);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, filter_flags);
  png_set_rows(png, info, rows);
  png_write_png(png, info, PNG_TRANSFORM_IDENTITY, nullptr);
  return true;
}

struct ReadSource {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::size_t offset = 0;
};

void ReadFromSpan(png_structp png, png_bytep out, png_size_t length) {
  auto* source = static_cast<ReadSource*>(png_get_io_ptr(png));
  if (length > source->size - source->offset) png_error(png, "PNG data ends early");
  std::memcpy(out, source->data + source->offset, length);
  source->offset += length;
}

struct ReadHeader {
  png_uint_32 width = 0, height = 0;
  int channels = 0;
};

bool ReadInfo(png_structp png, png_infop info, ReadSource* source, ReadHeader* header) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, source, ReadFromSpan);
  // A decoder for our own tests and clients, not for hostile giants.
  png_set_user_limits(png, 1u << 15, 1u << 15);
  png_read_info(png, info);
  int bit_depth = 0, color_type = 0;
  png_get_IHDR(png, info, &header->width, &header->height, &bit_depth, &color_type, nullptr,
               nullptr, nullptr);
  // Normalise every PNG to 8-bit RGB or RGBA.
  if (bit_depth == 16) png_set_strip_16(png);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (color_type == PNG_COLOR_TYPE_GRAY || color_type == PNG_COLOR_TYPE_GRAY_ALPHA) {
    png_set_gray_to_rgb(png);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  header->channels = png_get_channels(png, info);
  return true;
}

bool ReadRows(png_structp png, png_infop info, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, info);
  return true;
}

}  // namespace

std::vector<std::uint8_t> encode_png(const Image& image, const PngOptions& options) {
  if (image.channels != 3 && image.channels != 4) {
    throw InvalidRequest("channels", "PNG images have 3 (RGB) or 4 (RGBA) channels");
  }
  if (image.width_px <= 0 || image.height_px <= 0) {
    throw InvalidRequest("width", "image is empty");
  }
  const auto row_bytes = static_cast<std::size_t>(image.width_px) * image.channels;
  if (image.pixels.size() != row_bytes * static_cast<std::size_t>(image.height_px)) {
    throw InvalidRequest("pixels", "pixel buffer does not match width * height * channels");
  }
  if (options.compression_level < 0 || options.compression_level > 9) {
    throw InvalidRequest("compression_level", "zlib compression level must be 0..9");
  }
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height_px));
  for (std::size_t y = 0; y < rows.size(); ++y) {
    // libpng's row type is non-const but png_write_png only reads rows.
    rows[y] = const_cast<png_bytep>(image.pixels.data() + y * row_bytes);
  }
  std::vector<std::uint8_t> out;
  out.reserve(row_bytes * rows.size() / 8 + 1024);
  PngErrorSink sink;
  PngWriteHandle handle(&sink);
  if (!WriteRows(handle.png(), handle.info(), image, options.compression_level,
                 FilterFlags(options.filter), rows.data(), &out)) {
    throw BackendError("png", std::string("PNG encoding failed: ") + sink.message);
  }
  return out;
}

Image decode_png(std::span<const std::uint8_t> png_bytes) {
  if (png_bytes.size() < 8 || png_sig_cmp(png_bytes.data(), 0, 8) != 0) {
    throw InvalidRequest("png", "not a PNG file (bad signature)");
  }
  PngErrorSink sink;
  PngReadHandle handle(&sink);
  ReadSource source{png_bytes.data(), png_bytes.size(), 0};
  ReadHeader header;
  if (!ReadInfo(handle.png(), handle.info(), &source, &header)) {
    throw InvalidRequest("png", std::string("bad PNG header: ") + sink.message);
  }
  if (header.channels != 3 && header.channels != 4) {
    throw InvalidRequest("png", "unexpected channel count " + std::to_string(header.channels));
  }
  Image image;
  image.width_px = static_cast<int>(header.width);
  image.height_px = static_cast<int>(header.height);
  image.channels = header.channels;
  const auto row_bytes = static_cast<std::size_t>(image.width_px) * image.channels;
  image.pixels.assign(row_bytes * header.height, 0);
  std::vector<png_bytep> rows(header.height);
  for (std::size_t y = 0; y < rows.size(); ++y) rows[y] = image.pixels.data() + y * row_bytes;
  if (!ReadRows(handle.png(), handle.info(), rows.data())) {
    throw InvalidRequest("png", std::string("bad PNG data: ") + sink.message);
  }
  return image;
}

}  // namespace twomr::render
