// Validation and layout of a picture (no OpenGL).
//
// Order of decisions: validate -> world rectangle to show (request window or fit) -> margins
// from measured label sizes -> one scale for both axes (the shorter side of the window is
// widened) -> grid step (1-2-5, spaced so labels never touch) -> legend corner (the one crossing
// the fewest samples) -> scale bar in a free bottom corner -> texts.

#include "plan.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string>
#include <unordered_map>

#include "font.hpp"
#include "twomr/render/errors.hpp"

namespace twomr::render::detail {
namespace {

constexpr double kWheelWidthPerRadius = 0.6;  // radial thickness of a drawn wheel / r_w
constexpr double kMaxGeometry_m = 1e6;        // robot sizes beyond this are input errors
constexpr std::size_t kMaxIdCodepoints = 24;  // longer ids are shortened in the legend
// Grid lines are >= 57 px apart, so no picture has more; the bound also guarantees loops over
// k * step end even where k + 1 == k in double precision.
constexpr double kMaxGridLines = 200;

bool IsFinite(double v) { return std::isfinite(v); }

// {1, 2, 5} x 10^k: the smallest such value >= v (v > 0, finite).
double NiceCeil(double v) {
  const double exponent = std::floor(std::log10(v));
  const double base = std::pow(10.0, exponent);
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * base >= v * (1 - 1e-9)) return m * base;
  }
  return 10 * base;
}

// {1, 2, 5} x 10^k: the largest such value <= v (v > 0, finite).
double NiceFloor(double v) {
  const double exponent = std::floor(std::log10(v));
  const double base = std::pow(10.0, exponent);
  for (double m : {10.0, 5.0, 2.0, 1.0}) {
    if (m * base <= v * (1 + 1e-9)) return m * base;
  }
  return base;
}

// {1, 2, 5} x 10^k: the nearest such value to v on a log scale (v > 0, finite).
double NiceNearest(double v) {
  const double up = NiceCeil(v), down = NiceFloor(v);
  return (up / v < v / down) ? up : down;
}

double NextNice(double step) { return NiceCeil(step * 1.5); }

int DecimalsFor(double step_m) {
  return std::clamp(static_cast<int>(-std::floor(std::log10(step_m) + 1e-9)), 0, 12);
}

// Tick label: fixed decimals, a true minus sign (U+2212), never "-0".
std::string FormatValue(double value, int decimals) {
  char buffer[64];
  if (std::fabs(value) >= 1e15) {
    std::snprintf(buffer, sizeof buffer, "%.3g", std::fabs(value));
  } else {
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, std::fabs(value));
  }
  bool all_zero = true;
  for (const char* c = buffer; *c != 0; ++c) {
    if (*c >= '1' && *c <= '9') all_zero = false;
  }
  std::string text = buffer;
  if (value < 0 && !all_zero) text = "\u2212" + text;
  return text;
}

std::string FormatLength(double length_m) {
  char buffer[64];
  if (length_m < 1e-2) {
    std::snprintf(buffer, sizeof buffer, "%g mm", length_m * 1e3);
  } else if (length_m >= 1e3) {
    std::snprintf(buffer, sizeof buffer, "%g km", length_m * 1e-3);
  } else {
    std::snprintf(buffer, sizeof buffer, "%g m", length_m);
  }
  return buffer;
}

std::string ShortId(const std::string& id) {
  const std::u32string codepoints = DecodeUtf8(id);
  if (codepoints.size() <= kMaxIdCodepoints) return id;
  // Cut at a code point boundary of the original UTF-8 and add an ellipsis.
  std::size_t kept = 0, bytes = 0;
  while (bytes < id.size() && kept < kMaxIdCodepoints - 1) {
    const auto lead = static_cast<unsigned char>(id[bytes]);
    std::size_t length = lead < 0x80             ? 1
                         : (lead & 0xE0) == 0xC0 ? 2
                         : (lead & 0xF0) == 0xE0 ? 3
                                                 : 4;
    bytes += length;
    ++kept;
  }
  return id.substr(0, std::min(bytes, id.size())) + "\u2026";
}

void ValidateSize(const RenderRequest& request, const RenderLimits& limits) {
  const auto check = [](int value, int min_px, int max_px, const char* field) {
    if (value < min_px) {
      throw InvalidRequest(field, std::string(field) + " must be at least " +
                                      std::to_string(min_px) + " px, got " + std::to_string(value));
    }
    if (value > max_px) {
      throw LimitExceeded(field, std::string(field) + " " + std::to_string(value) +
                                     " px exceeds the limit of " + std::to_string(max_px) + " px");
    }
  };
  check(request.width_px, limits.min_width_px, limits.max_width_px, "width");
  check(request.height_px, limits.min_height_px, limits.max_height_px, "height");
}

// The smallest width of a window around `centre` that double arithmetic still resolves.
double MinimumSpan(double centre) { return 1e-9 * std::max(1.0, std::fabs(centre)); }

void ValidateWindow(const std::array<double, 4>& w) {
  for (double v : w) {
    if (!IsFinite(v)) throw InvalidRequest("window", "window values must be finite");
  }
  if (!(w[2] > w[0]) || !(w[3] > w[1])) {
    throw InvalidRequest("window", "window must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1");
  }
  const double span_x = w[2] - w[0], span_y = w[3] - w[1];
  if (!IsFinite(span_x) || !IsFinite(span_y)) {
    throw InvalidRequest("window", "window is too large");
  }
  if (span_x < MinimumSpan(0.5 * (w[0] + w[2])) || span_y < MinimumSpan(0.5 * (w[1] + w[3]))) {
    throw InvalidRequest("window", "window is too small to resolve at its position");
  }
}

void ValidateTrack(const RobotTrack& track, std::size_t index) {
  const std::string prefix = "tracks[" + std::to_string(index) + "]";
  const std::size_t n = track.x_m.size();
  if (track.y_m.size() != n || track.theta_rad.size() != n) {
    throw InvalidRequest(prefix, "robot '" + track.id + "': x, y and theta have different lengths");
  }
  const auto check_series = [&](const std::vector<double>& series, const char* name) {
    for (std::size_t k = 0; k < series.size(); ++k) {
      if (!IsFinite(series[k]) || std::fabs(series[k]) > 1e300) {
        throw InvalidRequest(prefix + "." + name + "[" + std::to_string(k) + "]",
                             "robot '" + track.id + "': " + name + "[" + std::to_string(k) +
                                 "] is not a finite number in range");
      }
    }
  };
  check_series(track.x_m, "x");
  check_series(track.y_m, "y");
  check_series(track.theta_rad, "theta");
  const auto check_size = [&](double value, const char* name) {
    if (!IsFinite(value) || value < 0 || value > kMaxGeometry_m) {
      throw InvalidRequest(prefix + "." + name, "robot '" + track.id + "': " + name +
                                                    " must be finite, >= 0 and <= 1e6 m");
    }
  };
  check_size(track.wheel_distance_m, "wheel_distance_m");
  check_size(track.wheel_radius_m, "wheel_radius_m");
  check_size(track.body_radius_m, "body_radius_m");
}

// Indices of the tracks to draw, in track order (so colours and legend order never depend on
// how the request lists them).
std::vector<std::size_t> SelectTracks(const RenderRequest& request,
                                      std::span<const RobotTrack> tracks) {
  std::unordered_map<std::string, std::size_t> by_id;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (!by_id.emplace(tracks[i].id, i).second) {
      throw InvalidRequest("tracks[" + std::to_string(i) + "].id",
                           "robot id '" + tracks[i].id + "' appears twice");
    }
  }
  std::vector<std::size_t> drawn;
  if (!request.robots) {
    for (std::size_t i = 0; i < tracks.size(); ++i) drawn.push_back(i);
    return drawn;
  }
  std::set<std::size_t> chosen;
  const auto& ids = *request.robots;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const std::string field = "robots[" + std::to_string(k) + "]";
    const auto found = by_id.find(ids[k]);
    if (found == by_id.end()) throw UnknownRobot(field, "unknown robot '" + ids[k] + "'");
    if (!chosen.insert(found->second).second) {
      throw InvalidRequest(field, "robot '" + ids[k] + "' is listed twice");
    }
  }
  drawn.assign(chosen.begin(), chosen.end());
  return drawn;
}

struct Box {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
  bool empty() const { return !(x1 >= x0); }
  void add(double x, double y, double r = 0) {
    x0 = std::min(x0, x - r);
    y0 = std::min(y0, y - r);
    x1 = std::max(x1, x + r);
    y1 = std::max(y1, y + r);
  }
};

// The world rectangle that fits every selected sample and footprint, with a margin.
std::array<double, 4> FitWindow(std::span<const RobotTrack> tracks,
                                const std::vector<std::size_t>& drawn) {
  Box box;
  double extent_max = 0;
  for (std::size_t index : drawn) {
    const RobotTrack& t = tracks[index];
    if (t.x_m.empty()) continue;
    for (std::size_t k = 0; k < t.x_m.size(); ++k) box.add(t.x_m[k], t.y_m[k]);
    const double extent = FootprintExtent(t);
    box.add(t.x_m.back(), t.y_m.back(), extent);
    extent_max = std::max(extent_max, extent);
  }
  if (box.empty()) return {-1.0, -1.0, 1.0, 1.0};
  const double cx = 0.5 * (box.x0 + box.x1), cy = 0.5 * (box.y0 + box.y1);
  double span = std::max(box.x1 - box.x0, box.y1 - box.y0);
  if (!IsFinite(span) || span > 1e300) {
    throw InvalidRequest("tracks", "the trajectories span too large a region to draw");
  }
  // A robot that has not moved still gets a picture a few footprints wide (or 1 m without one).
  if (span <= 0) span = extent_max > 0 ? 4 * extent_max : 1.0;
  const double min_span = std::max(MinimumSpan(std::max(std::fabs(cx), std::fabs(cy))),
                                   extent_max > 0 ? 4 * extent_max : 0.0);
  const double half_x = 0.5 * std::max(box.x1 - box.x0, min_span) + 0.06 * span;
  const double half_y = 0.5 * std::max(box.y1 - box.y0, min_span) + 0.06 * span;
  return {cx - half_x, cy - half_y, cx + half_x, cy + half_y};
}

}  // namespace

double FootprintExtent(const RobotTrack& track) {
  const double wheel_outer_m =
      track.wheel_radius_m > 0
          ? std::hypot(track.wheel_distance_m + 0.5 * kWheelWidthPerRadius * track.wheel_radius_m,
                       track.wheel_radius_m)
          : track.wheel_distance_m;
  return std::max(track.body_radius_m, wheel_outer_m);
}

double WheelWidthPerRadius() { return kWheelWidthPerRadius; }

namespace {

bool Overlap(const PixelRect& a, const PixelRect& b) {
  return a.x0_px < b.x1_px && b.x0_px < a.x1_px && a.y0_px < b.y1_px && b.y0_px < a.y1_px;
}

// How much of the drawing a box would hide: samples inside it, and a footprint counts as 1000.
std::size_t HiddenBy(const PixelRect& box, const WorldToPixel& to_pixel,
                     std::span<const RobotTrack> tracks, const std::vector<std::size_t>& drawn) {
  std::size_t count = 0;
  for (std::size_t index : drawn) {
    const RobotTrack& t = tracks[index];
    for (std::size_t k = 0; k < t.x_m.size(); ++k) {
      const auto p = to_pixel(t.x_m[k], t.y_m[k]);
      if (box.contains(p[0], p[1])) ++count;
    }
    if (!t.x_m.empty()) {
      const auto p = to_pixel(t.x_m.back(), t.y_m.back());
      const double reach = FootprintExtent(t) * to_pixel.scale_px_per_m;
      if (Overlap(box, PixelRect{p[0] - reach, p[1] - reach, p[0] + reach, p[1] + reach})) {
        count += 1000;
      }
    }
  }
  return count;
}

}  // namespace

Plan MakePlan(const RenderRequest& request, std::span<const RobotTrack> tracks,
              const RenderOptions& options) {
  ValidateSize(request, options.limits);
  if (request.window_m) ValidateWindow(*request.window_m);
  Plan plan;
  Layout& layout = plan.layout;
  layout.width_px = request.width_px;
  layout.height_px = request.height_px;
  layout.drawn = SelectTracks(request, tracks);
  for (std::size_t index : layout.drawn) ValidateTrack(tracks[index], index);

  const int width = request.width_px, height = request.height_px;
  const int short_side = std::min(width, height);
  plan.unit_px = std::max(0.6, short_side / 800.0);
  const double u = plan.unit_px;
  layout.path_width_px = std::clamp(2.25 * u, 1.5, 9.0);
  bool decorations = short_side >= 160;
  const int font_px = std::clamp(static_cast<int>(std::lround(short_side * 0.0175)), 10, 40);

  const std::array<double, 4> wanted =
      request.window_m ? *request.window_m : FitWindow(tracks, layout.drawn);

  Font* font = decorations ? &Font::for_thread(options.font_path) : nullptr;
  const auto text_width = [&](const std::string& s) { return font->measure(s, font_px).width_px; };
  TextMetrics line{};
  if (font != nullptr) line = font->measure("0", font_px);
  const int pad = static_cast<int>(std::lround(0.6 * font_px));
  const int gap = std::max(2, static_cast<int>(std::lround(0.3 * font_px)));
  const int tick = static_cast<int>(std::round(4 * u));
  const double inset = std::round(0.6 * font_px);  // boxes inside the plot keep off the frame

  // Top and bottom margins depend on the font only; left and right on the tick labels.
  int top = 1, bottom = 1, left = 1, right = 1;
  const auto set_vertical_margins = [&] {
    if (decorations) {
      top = pad + (request.title.empty() ? 0 : line.height_px() + gap) + line.height_px() / 2 + 1;
      bottom = pad + line.height_px() + gap + line.height_px() + gap + tick;
    } else {
      top = bottom = 1;
    }
  };
  set_vertical_margins();

  // Fits the wanted window into the plot with one scale, then picks the grid step. The left
  // margin depends on the y labels, whose widths depend on the step, which depends on the scale,
  // which depends on the margin: a few passes settle it. False when the plot has no room.
  double scale = 1, step = 1;
  std::array<double, 4> window{};
  const auto fit = [&](int extra_right_px) -> bool {
    std::string widest_y = "\u22120.00", widest_x = "\u22120.00";
    for (int pass = 0; pass < 4; ++pass) {
      if (decorations) {
        left = pad + line.height_px() + gap + text_width(widest_y) + gap + tick;
        right = pad + text_width(widest_x) / 2 + 1 + extra_right_px;
      } else {
        left = right = 1;
      }
      const int plot_w = width - left - right, plot_h = height - top - bottom;
      if (plot_w < 8 || plot_h < 8) return false;
      const double span_x = wanted[2] - wanted[0], span_y = wanted[3] - wanted[1];
      scale = std::min(plot_w / span_x, plot_h / span_y);
      if (!IsFinite(scale) || scale <= 0) {
        throw InvalidRequest(request.window_m ? "window" : "tracks", "cannot scale the window");
      }
      const double cx = 0.5 * (wanted[0] + wanted[2]), cy = 0.5 * (wanted[1] + wanted[3]);
      const double half_x = 0.5 * plot_w / scale, half_y = 0.5 * plot_h / scale;
      window = {cx - half_x, cy - half_y, cx + half_x, cy + half_y};
      // Grid lines about 90 px apart (1-2-5 steps), never so close that labels touch.
      const double target_px =
          decorations ? std::max(90.0 * u, 4.0 * font_px) : std::max(8.0, short_side / 4.0);
      step = NiceNearest(target_px / scale);
      if (!decorations) return true;
      for (int guard = 0; guard < 60; ++guard) {
        const int decimals = DecimalsFor(step);
        int widest = 0;
        for (double v : {window[0], window[2]}) {
          widest = std::max(widest, text_width(FormatValue(std::round(v / step) * step, decimals)));
        }
        if (step * scale >= widest + font_px && step * scale >= 2.0 * line.height_px()) break;
        step = NextNice(step);
      }
      const int decimals = DecimalsFor(step);
      const auto widest_label = [&](double lo, double hi) {
        std::string best = FormatValue(0, decimals);
        int best_px = text_width(best);
        const double first = std::ceil(lo / step);
        for (double k = first; k * step <= hi && k < first + kMaxGridLines; k += 1) {
          std::string label = FormatValue(k * step, decimals);
          if (const int w = text_width(label); w > best_px) {
            best_px = w;
            best = std::move(label);
          }
        }
        return best;
      };
      const std::string now_y = widest_label(window[1], window[3]);
      const std::string now_x = widest_label(window[0], window[2]);
      const bool settled =
          text_width(now_y) <= text_width(widest_y) && text_width(now_x) <= text_width(widest_x);
      widest_y = now_y;
      widest_x = now_x;
      if (settled && pass > 0) return true;
    }
    return true;
  };
  if (decorations && !fit(0)) decorations = false;  // labels would leave no room for a plot
  if (!decorations) {
    font = nullptr;
    set_vertical_margins();
    if (!fit(0)) throw InvalidRequest("width", "the picture is too small to lay out");
  }

  // Legend rows: one per robot, then the two marker explanations; rows that do not fit in 60%
  // of the plot's height are summarised as "+N more".
  const int row_h = static_cast<int>(std::lround(1.35 * font_px));
  const int legend_pad = static_cast<int>(std::lround(0.5 * font_px));
  const int swatch_w = 2 * font_px;
  std::vector<LegendRow> rows;
  std::vector<std::string> row_texts;
  double legend_w = 0, legend_h = 0;
  if (decorations && !layout.drawn.empty()) {
    const int max_rows =
        std::max(0, static_cast<int>((0.6 * (height - top - bottom) - 2 * legend_pad) / row_h));
    const std::size_t robot_rows = layout.drawn.size();
    std::size_t shown = robot_rows;
    const bool more = static_cast<int>(robot_rows) + 2 > max_rows;
    if (more) shown = static_cast<std::size_t>(std::max(0, max_rows - 3));
    for (std::size_t k = 0; k < shown; ++k) {
      rows.push_back({LegendRow::Kind::robot, layout.drawn[k], 0, 0, 0});
      row_texts.push_back(ShortId(tracks[layout.drawn[k]].id));
    }
    if (more) {
      rows.push_back({LegendRow::Kind::more, 0, 0, 0, 0});
      // Appended piecewise: g++ 12 warns falsely (-Wrestrict) on "literal" + std::string&&.
      std::string summary = "+";
      summary += std::to_string(robot_rows - shown);
      summary += " more";
      row_texts.push_back(std::move(summary));
    }
    rows.push_back({LegendRow::Kind::start_marker, 0, 0, 0, 0});
    row_texts.push_back("start");
    rows.push_back({LegendRow::Kind::footprint_marker, 0, 0, 0, 0});
    row_texts.push_back("last pose");
    if (static_cast<int>(rows.size()) > std::max(max_rows, 0) || shown == 0) rows.clear();
    int widest_text = 0;
    for (const std::string& text : row_texts) widest_text = std::max(widest_text, text_width(text));
    legend_w = legend_pad + swatch_w + gap + widest_text + legend_pad;
    legend_h = 2.0 * legend_pad + static_cast<double>(rows.size()) * row_h;
  }

  const auto plot_rect = [&] {
    return PixelRect{static_cast<double>(left), static_cast<double>(top),
                     static_cast<double>(width - right), static_cast<double>(height - bottom)};
  };
  const auto mapping = [&] {
    return WorldToPixel{window[0], window[3], scale, static_cast<double>(left),
                        static_cast<double>(top)};
  };
  // Boxes inside the plot, in order of preference: top-right, top-left, bottom-right, bottom-left.
  const auto corner = [&](int which, double w, double h) {
    const PixelRect plot = plot_rect();
    const double x0 = (which == 0 || which == 2) ? plot.x1_px - inset - w : plot.x0_px + inset;
    const double y0 = which < 2 ? plot.y0_px + inset : plot.y1_px - inset - h;
    return PixelRect{x0, y0, x0 + w, y0 + h};
  };

  // Legend: inside, in the corner that hides the least; if every corner hides some of the
  // drawing, beside the plot on the right, as long as the plot keeps 65% of its width.
  int legend_corner = -1;  // 0..3 inside, 4 outside, -1 none
  if (!rows.empty()) {
    const PixelRect plot = plot_rect();
    const bool fits_inside = legend_w <= 0.45 * (plot.x1_px - plot.x0_px);
    std::size_t best = std::numeric_limits<std::size_t>::max();
    if (fits_inside) {
      for (int which = 0; which < 4; ++which) {
        const std::size_t hidden =
            HiddenBy(corner(which, legend_w, legend_h), mapping(), tracks, layout.drawn);
        if (hidden < best) {
          best = hidden;
          legend_corner = which;
        }
      }
    }
    if (legend_corner < 0 || best > 0) {
      const double inside_plot_w = plot.x1_px - plot.x0_px;
      const int beside = static_cast<int>(std::ceil(legend_w + inset));
      if (fit(beside) && (width - left - right) >= 0.65 * inside_plot_w) {
        legend_corner = 4;
      } else {
        fit(0);
      }
    }
  }

  layout.decorations = decorations;
  layout.font_px = decorations ? font_px : 0;
  plan.tick_length_px = decorations ? tick : 0;
  layout.plot = plot_rect();
  layout.window_m = window;
  layout.to_pixel = mapping();
  layout.grid_step_m = step;
  const PixelRect& plot = layout.plot;

  // Grid lines, snapped to whole pixels so a 1-px line is crisp.
  const int decimals = DecimalsFor(step);
  const double first_x = std::ceil(window[0] / step), first_y = std::ceil(window[1] / step);
  for (double k = first_x; k * step <= window[2] && k < first_x + kMaxGridLines; k += 1) {
    const int column = static_cast<int>(std::floor(layout.to_pixel(k * step, 0)[0]));
    if (column >= left && column < width - right) plan.grid_x.push_back({k * step, column});
  }
  for (double k = first_y; k * step <= window[3] && k < first_y + kMaxGridLines; k += 1) {
    const int row = static_cast<int>(std::floor(layout.to_pixel(0, k * step)[1]));
    if (row >= top && row < height - bottom) plan.grid_y.push_back({k * step, row});
  }

  // Tiny robots are drawn larger (never below ~6 px radius) so the footprint stays visible.
  for (std::size_t index : layout.drawn) {
    const double extent_px = FootprintExtent(tracks[index]) * scale;
    const double min_px = 6.0 * u;
    plan.footprint_scale.push_back(extent_px > 0 && extent_px < min_px ? min_px / extent_px : 1.0);
  }

  if (!decorations) return plan;

  // Tick labels and axis titles.
  for (const GridLine& g : plan.grid_x) {
    const std::string label = FormatValue(g.value_m, decimals);
    plan.texts.push_back({label, g.pixel - text_width(label) / 2, height - bottom + tick + gap,
                          font_px, style::text, false});
  }
  for (const GridLine& g : plan.grid_y) {
    const std::string label = FormatValue(g.value_m, decimals);
    plan.texts.push_back({label, left - tick - gap - text_width(label),
                          g.pixel - line.height_px() / 2, font_px, style::text, false});
  }
  const int plot_cx = (left + width - right) / 2, plot_cy = (top + height - bottom) / 2;
  plan.texts.push_back({"x (m)", plot_cx - text_width("x (m)") / 2, height - pad - line.height_px(),
                        font_px, style::text, false});
  plan.texts.push_back(
      {"y (m)", pad, plot_cy - text_width("y (m)") / 2, font_px, style::text, true});
  if (!request.title.empty()) {
    plan.texts.push_back(
        {request.title, plot_cx - text_width(request.title) / 2, pad, font_px, style::text, false});
  }

  if (legend_corner >= 0) {
    if (legend_corner == 4) {
      const double x0 = plot.x1_px + inset;
      layout.legend = PixelRect{x0, plot.y0_px, x0 + legend_w, plot.y0_px + legend_h};
    } else {
      layout.legend = corner(legend_corner, legend_w, legend_h);
    }
    for (std::size_t k = 0; k < rows.size(); ++k) {
      LegendRow row = rows[k];
      row.swatch_x0_px = layout.legend.x0_px + legend_pad;
      row.swatch_x1_px = row.swatch_x0_px + swatch_w;
      row.centre_y_px = layout.legend.y0_px + legend_pad + (static_cast<double>(k) + 0.5) * row_h;
      plan.legend_rows.push_back(row);
      plan.texts.push_back({row_texts[k], static_cast<int>(std::lround(row.swatch_x1_px)) + gap,
                            static_cast<int>(std::lround(row.centre_y_px)) - line.height_px() / 2,
                            font_px, style::text, false});
    }
  }

  // Scale bar: about a fifth of the plot's width, in the bottom corner that hides the least
  // and is not the legend's.
  const double bar_m = NiceFloor(0.2 * (window[2] - window[0]));
  const double bar_px = bar_m * scale;
  const std::string bar_label = FormatLength(bar_m);
  const double bar_box_w =
      std::max(bar_px, static_cast<double>(text_width(bar_label))) + 2 * legend_pad;
  const double bar_box_h = legend_pad + line.height_px() + gap + 6 * u + legend_pad;
  if (IsFinite(bar_px) && bar_box_w <= 0.45 * (plot.x1_px - plot.x0_px) &&
      bar_box_h <= 0.25 * (plot.y1_px - plot.y0_px)) {
    int best_corner = -1;
    std::size_t best = std::numeric_limits<std::size_t>::max();
    for (int which : {3, 2}) {
      const PixelRect box = corner(which, bar_box_w, bar_box_h);
      if (legend_corner >= 0 && Overlap(box, layout.legend)) continue;
      const std::size_t hidden = HiddenBy(box, layout.to_pixel, tracks, layout.drawn);
      if (hidden < best) {
        best = hidden;
        best_corner = which;
      }
    }
    if (best_corner >= 0) {
      const PixelRect box = corner(best_corner, bar_box_w, bar_box_h);
      layout.scale_bar = box;
      layout.scale_bar_m = bar_m;
      const double bar_cx = 0.5 * (box.x0_px + box.x1_px);
      plan.scale_bar_x0_px = std::round(bar_cx - 0.5 * bar_px);
      plan.scale_bar_x1_px = plan.scale_bar_x0_px + bar_px;
      plan.scale_bar_y_px = box.y1_px - legend_pad - 3 * u;
      plan.texts.push_back(
          {bar_label, static_cast<int>(std::lround(bar_cx)) - text_width(bar_label) / 2,
           static_cast<int>(std::lround(box.y0_px)) + legend_pad, font_px, style::text, false});
    }
  }
  return plan;
}

}  // namespace twomr::render::detail
