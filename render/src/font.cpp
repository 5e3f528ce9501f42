#include "font.hpp"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cmath>

#include "twomr/render/errors.hpp"

namespace twomr::render::detail {
namespace {

// The one owner of a thread's FT_Library.
class FtLibrary {
 public:
  FtLibrary() {
    if (const FT_Error error = FT_Init_FreeType(&library_); error != 0) {
      throw BackendError("font",
                         "FT_Init_FreeType failed (FreeType error " + std::to_string(error) + ")");
    }
  }
  ~FtLibrary() { FT_Done_FreeType(library_); }
  FtLibrary(const FtLibrary&) = delete;
  FtLibrary& operator=(const FtLibrary&) = delete;
  FT_Library get() const { return library_; }

 private:
  FT_Library library_ = nullptr;
};

FtLibrary& ThreadLibrary() {
  // Faces (in Font) are destroyed before the library: thread_local objects die in reverse order
  // of construction, and the library is always constructed first (Font's constructor calls this).
  thread_local FtLibrary library;
  return library;
}

}  // namespace

struct Font::Impl {
  FT_Face face = nullptr;
  ~Impl() {
    if (face != nullptr) FT_Done_Face(face);
  }
};

Font::Font(const std::string& font_path) : impl_(std::make_unique<Impl>()) {
  FT_Library library = ThreadLibrary().get();
  if (const FT_Error error = FT_New_Face(library, font_path.c_str(), 0, &impl_->face); error != 0) {
    impl_->face = nullptr;
    throw BackendError("font", "cannot load font '" + font_path + "' (FreeType error " +
                                   std::to_string(error) + ")");
  }
  if (!FT_IS_SCALABLE(impl_->face)) {
    throw BackendError("font", "font '" + font_path + "' is not scalable");
  }
}

Font::~Font() = default;

Font& Font::for_thread(const std::string& font_path) {
  ThreadLibrary();  // constructed before any thread_local Font, so destroyed after them
  thread_local std::map<std::string, std::unique_ptr<Font>> fonts;
  auto found = fonts.find(font_path);
  if (found == fonts.end()) {
    auto font = std::unique_ptr<Font>(new Font(font_path));
    found = fonts.emplace(font_path, std::move(font)).first;
  }
  return *found->second;
}

void Font::set_size(int size_px) {
  if (size_px == current_size_px_) return;
  if (const FT_Error error = FT_Set_Pixel_Sizes(impl_->face, 0, static_cast<FT_UInt>(size_px));
      error != 0) {
    throw BackendError("font", "FT_Set_Pixel_Sizes(" + std::to_string(size_px) +
                                   ") failed (FreeType error " + std::to_string(error) + ")");
  }
  current_size_px_ = size_px;
}

const Font::Glyph& Font::glyph(char32_t codepoint, int size_px) {
  const auto key = std::make_pair(size_px, codepoint);
  if (auto found = glyphs_.find(key); found != glyphs_.end()) return found->second;
  if (glyphs_.size() > 8192) glyphs_.clear();  // many sizes and scripts: keep memory bounded
  set_size(size_px);
  FT_Face face = impl_->face;
  FT_UInt index = FT_Get_Char_Index(face, codepoint);  // 0 (.notdef box) for a missing glyph
  if (const FT_Error error = FT_Load_Glyph(face, index, FT_LOAD_DEFAULT); error != 0) {
    throw BackendError("font",
                       "FT_Load_Glyph failed (FreeType error " + std::to_string(error) + ")");
  }
  if (const FT_Error error = FT_Render_Glyph(face->glyph, FT_RENDER_MODE_NORMAL); error != 0) {
    throw BackendError("font",
                       "FT_Render_Glyph failed (FreeType error " + std::to_string(error) + ")");
  }
  const FT_GlyphSlot slot = face->glyph;
  Glyph glyph;
  glyph.left_px = slot->bitmap_left;
  glyph.top_px = slot->bitmap_top;
  glyph.width_px = static_cast<int>(slot->bitmap.width);
  glyph.height_px = static_cast<int>(slot->bitmap.rows);
  glyph.advance_26_6 = slot->advance.x;
  glyph.coverage.resize(static_cast<std::size_t>(glyph.width_px) * glyph.height_px);
  if (slot->bitmap.pixel_mode == FT_PIXEL_MODE_GRAY) {
    for (int row = 0; row < glyph.height_px; ++row) {
      const unsigned char* src =
          slot->bitmap.buffer + static_cast<std::ptrdiff_t>(row) * slot->bitmap.pitch;
      std::copy(src, src + glyph.width_px,
                glyph.coverage.begin() + static_cast<std::ptrdiff_t>(row) * glyph.width_px);
    }
  } else {
    glyph.width_px = glyph.height_px = 0;  // no colour or mono glyphs in DejaVu; skip safely
    glyph.coverage.clear();
  }
  return glyphs_.emplace(key, std::move(glyph)).first->second;
}

TextMetrics Font::measure(std::string_view utf8, int size_px) {
  set_size(size_px);
  const FT_Size_Metrics& metrics = impl_->face->size->metrics;
  TextMetrics result;
  result.ascent_px = static_cast<int>((metrics.ascender + 63) / 64);
  result.descent_px = static_cast<int>((-metrics.descender + 63) / 64);
  long pen_26_6 = 0;
  for (char32_t codepoint : DecodeUtf8(utf8)) pen_26_6 += glyph(codepoint, size_px).advance_26_6;
  result.width_px = static_cast<int>((pen_26_6 + 63) / 64);
  return result;
}

TextMask Font::rasterize(std::string_view utf8, int size_px) {
  const std::u32string text = DecodeUtf8(utf8);
  const TextMetrics metrics = measure(utf8, size_px);
  TextMask mask;
  mask.ascent_px = metrics.ascent_px;
  mask.height_px = metrics.height_px();
  // Glyphs may overhang their advance box by a pixel or two (italics, 'j'); give them room.
  const int pad_px = std::max(2, size_px / 4);
  mask.width_px = metrics.width_px + 2 * pad_px;
  mask.origin_x_px = pad_px;
  mask.coverage.assign(static_cast<std::size_t>(mask.width_px) * mask.height_px, 0);
  long pen_26_6 = static_cast<long>(pad_px) * 64;
  for (char32_t codepoint : text) {
    const Glyph& g = glyph(codepoint, size_px);
    const int origin_x = static_cast<int>((pen_26_6 + 32) / 64) + g.left_px;
    const int origin_y = mask.ascent_px - g.top_px;
    for (int row = 0; row < g.height_px; ++row) {
      const int y = origin_y + row;
      if (y < 0 || y >= mask.height_px) continue;
      for (int col = 0; col < g.width_px; ++col) {
        const int x = origin_x + col;
        if (x < 0 || x >= mask.width_px) continue;
        std::uint8_t& out = mask.coverage[static_cast<std::size_t>(y) * mask.width_px + x];
        const int sum = out + g.coverage[static_cast<std::size_t>(row) * g.width_px + col];
        out = static_cast<std::uint8_t>(std::min(sum, 255));
      }
    }
    pen_26_6 += g.advance_26_6;
  }
  return mask;
}

std::u32string DecodeUtf8(std::string_view utf8) {
  std::u32string out;
  out.reserve(utf8.size());
  std::size_t i = 0;
  while (i < utf8.size()) {
    const auto byte = static_cast<unsigned char>(utf8[i]);
    char32_t codepoint = 0xFFFD;
    std::size_t length = 1;
    if (byte < 0x80) {
      codepoint = byte;
    } else if ((byte & 0xE0) == 0xC0) {
      length = 2;
      codepoint = byte & 0x1F;
    } else if ((byte & 0xF0) == 0xE0) {
      length = 3;
      codepoint = byte & 0x0F;
    } else if ((byte & 0xF8) == 0xF0) {
      length = 4;
      codepoint = byte & 0x07;
    } else {
      length = 0;  // stray continuation or invalid lead byte
    }
    bool valid = length > 0 && i + length <= utf8.size();
    for (std::size_t k = 1; valid && k < length; ++k) {
      const auto next = static_cast<unsigned char>(utf8[i + k]);
      if ((next & 0xC0) != 0x80) {
        valid = false;
      } else {
        codepoint = (codepoint << 6) | (next & 0x3F);
      }
    }
    if (valid && length > 1) {
      static constexpr char32_t kMinimum[] = {0, 0, 0x80, 0x800, 0x10000};
      if (codepoint < kMinimum[length] || codepoint > 0x10FFFF ||
          (codepoint >= 0xD800 && codepoint <= 0xDFFF)) {
        valid = false;
      }
    }
    if (!valid) {
      out.push_back(0xFFFD);
      i += 1;
      continue;
    }
    if (codepoint >= 0x20 && codepoint != 0x7F) out.push_back(codepoint);
    i += length;
  }
  return out;
}

void BlendMask(Image& image, const TextMask& mask, int x_px, int y_px, Rgb colour,
               bool rotate_ccw) {
  const int out_width = rotate_ccw ? mask.height_px : mask.width_px;
  const int out_height = rotate_ccw ? mask.width_px : mask.height_px;
  const int channels = image.channels;
  for (int v = 0; v < out_height; ++v) {
    const int y = y_px + v;
    if (y < 0 || y >= image.height_px) continue;
    for (int u = 0; u < out_width; ++u) {
      const int x = x_px + u;
      if (x < 0 || x >= image.width_px) continue;
      // Turned 90 degrees CCW: output (u, v) shows mask column (W-1-v), row u.
      const int mask_x = rotate_ccw ? mask.width_px - 1 - v : u;
      const int mask_y = rotate_ccw ? u : v;
      const int alpha = mask.coverage[static_cast<std::size_t>(mask_y) * mask.width_px + mask_x];
      if (alpha == 0) continue;
      std::uint8_t* pixel =
          image.pixels.data() + (static_cast<std::size_t>(y) * image.width_px + x) * channels;
      const std::uint8_t source[3] = {colour.r, colour.g, colour.b};
      for (int c = 0; c < 3; ++c) {
        pixel[c] =
            static_cast<std::uint8_t>((source[c] * alpha + pixel[c] * (255 - alpha) + 127) / 255);
      }
    }
  }
}

}  // namespace twomr::render::detail
