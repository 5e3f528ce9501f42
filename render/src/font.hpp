#pragma once
// Text with FreeType: measuring strings and rasterising them into coverage masks, which the
// renderer composites over the filtered picture. FreeType objects are not shared between threads
// (an FT_Library and its faces may only be used by one thread at a time), so every thread gets its
// own library, faces and glyph cache through Font::for_thread().

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "twomr/render/png.hpp"
#include "twomr/render/scene.hpp"

namespace twomr::render::detail {

struct TextMetrics {
  int width_px = 0;    // advance width of the whole string
  int ascent_px = 0;   // above the baseline (font ascender)
  int descent_px = 0;  // below the baseline (positive)
  int height_px() const { return ascent_px + descent_px; }
};

// Coverage (0..255) of a rendered string; row 0 is the top, baseline at `ascent_px`, the pen
// starts at column `origin_x_px` (glyphs may overhang their advance box on either side).
struct TextMask {
  int width_px = 0;
  int height_px = 0;
  int ascent_px = 0;
  int origin_x_px = 0;
  std::vector<std::uint8_t> coverage;
};

class Font {
 public:
  // The calling thread's face for this file (loaded on first use). Throws BackendError("font").
  static Font& for_thread(const std::string& font_path);

  TextMetrics measure(std::string_view utf8, int size_px);
  TextMask rasterize(std::string_view utf8, int size_px);

  ~Font();
  Font(const Font&) = delete;
  Font& operator=(const Font&) = delete;

 private:
  struct Glyph {
    int left_px = 0;  // bitmap origin relative to the pen
    int top_px = 0;   // bitmap top above the baseline
    int width_px = 0;
    int height_px = 0;
    long advance_26_6 = 0;  // pen advance, 1/64 px
    std::vector<std::uint8_t> coverage;
  };
  struct Impl;

  explicit Font(const std::string& font_path);
  const Glyph& glyph(char32_t codepoint, int size_px);
  void set_size(int size_px);

  std::unique_ptr<Impl> impl_;
  std::map<std::pair<int, char32_t>, Glyph> glyphs_;
  int current_size_px_ = 0;
};

// UTF-8 to code points: invalid sequences become U+FFFD, control characters are dropped.
std::u32string DecodeUtf8(std::string_view utf8);

// Blends `colour` into an RGB image with the mask as alpha, its top-left at (x_px, y_px). With
// rotate_ccw the mask is turned 90 degrees counter-clockwise first (text reading bottom to top)
// and (x_px, y_px) is the top-left of the turned mask. Parts outside the image are skipped.
void BlendMask(Image& image, const TextMask& mask, int x_px, int y_px, Rgb colour,
               bool rotate_ccw = false);

}  // namespace twomr::render::detail
