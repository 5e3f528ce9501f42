// The renderer draws what the layout says where the layout says: paths in their palette colour
// along the world-to-pixel line, the footprint at the last pose with the wheels at their true
// angles, repeatable bytes, several threads at once, and errors that name the field at fault.

#include "twomr/render/renderer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <numbers>
#include <thread>
#include <vector>

#include "render_test_util.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/render/offscreen_context.hpp"
#include "twomr/render/png.hpp"

namespace twomr::render {
namespace {

using testing::ColourDistance;
using testing::IsEmptyPixel;
using testing::NearestColourDistance;
using testing::StraightTrack;

struct PixelPoint {
  int x, y;
  double fx, fy;
};

PixelPoint ToPixel(const Layout& layout, double x_m, double y_m) {
  const auto p = layout.to_pixel(x_m, y_m);
  return {static_cast<int>(std::floor(p[0])), static_cast<int>(std::floor(p[1])), p[0], p[1]};
}

bool Free(const Layout& layout, double fx, double fy) {
  return layout.plot.contains(fx, fy) && !layout.legend.contains(fx, fy) &&
         !layout.scale_bar.contains(fx, fy);
}

TEST(Renderer, PngDecodesToTheRequestedSize) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 1, 0.5)};
  for (auto [w, h] : {std::pair{800, 800}, {640, 360}, {333, 517}, {16, 16}, {17, 300}}) {
    RenderRequest request;
    request.width_px = w;
    request.height_px = h;
    const Image image = decode_png(renderer.render_png(request, tracks));
    EXPECT_EQ(image.width_px, w);
    EXPECT_EQ(image.height_px, h);
    EXPECT_EQ(image.channels, 3);
  }
}

TEST(Renderer, StraightLineIsDrawnInItsColourAlongTheWorldToPixelLine) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 2, 1)};
  RenderRequest request;
  const Layout layout = renderer.layout(request, tracks);
  const Image image = decode_png(renderer.render_png(request, tracks));
  const Rgb colour = robot_colour(0);

  // Unit normal to the line in pixel space (y down).
  const auto a = layout.to_pixel(0, 0), b = layout.to_pixel(2, 1);
  const double length = std::hypot(b[0] - a[0], b[1] - a[1]);
  const double nx = -(b[1] - a[1]) / length, ny = (b[0] - a[0]) / length;

  int on_line = 0, far_checked = 0;
  for (double f = 0.12; f <= 0.82; f += 0.035) {
    const PixelPoint p = ToPixel(layout, 2 * f, f);
    ASSERT_TRUE(Free(layout, p.fx, p.fy)) << "f=" << f << " lies under the legend or scale bar";
    EXPECT_LE(ColourDistance(image, p.x, p.y, colour), 4)
        << "f=" << f << " pixel (" << p.x << "," << p.y << ")";
    ++on_line;
    // The stroke is a couple of pixels wide: 6 px and 30 px off the line there is nothing.
    for (double offset : {-30.0, -6.0, 6.0, 30.0}) {
      const double qx = p.fx + offset * nx, qy = p.fy + offset * ny;
      if (!Free(layout, qx, qy)) continue;
      EXPECT_TRUE(IsEmptyPixel(image, static_cast<int>(qx), static_cast<int>(qy)))
          << "offset " << offset << " px from f=" << f;
      ++far_checked;
    }
  }
  EXPECT_GE(on_line, 15);
  EXPECT_GE(far_checked, 40);
  EXPECT_NEAR(layout.path_width_px, 2.25, 1e-12);
}

TEST(Renderer, WholeWindowKeepsOneScaleAndShowsTheRequestedWindow) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 2, 1)};
  RenderRequest request;
  request.width_px = 900;
  request.height_px = 500;
  request.window_m = std::array<double, 4>{-1, -1, 3, 3};
  const Layout layout = renderer.layout(request, tracks);
  const auto& w = layout.window_m;
  EXPECT_LE(w[0], -1);
  EXPECT_LE(w[1], -1 + 1e-12);
  EXPECT_GE(w[2], 3);
  EXPECT_GE(w[3], 3 - 1e-12);
  const double plot_w = layout.plot.x1_px - layout.plot.x0_px;
  const double plot_h = layout.plot.y1_px - layout.plot.y0_px;
  // One scale: the world window has the plot's aspect ratio.
  EXPECT_NEAR((w[2] - w[0]) / (w[3] - w[1]), plot_w / plot_h, 1e-9);
  EXPECT_NEAR(plot_w / (w[2] - w[0]), layout.to_pixel.scale_px_per_m, 1e-9);
  // The requested window's corners land inside the plot.
  for (auto [x, y] : {std::pair{-1.0, -1.0}, {3.0, 3.0}, {-1.0, 3.0}, {3.0, -1.0}}) {
    const auto p = layout.to_pixel(x, y);
    EXPECT_GE(p[0], layout.plot.x0_px - 1e-9);
    EXPECT_LE(p[0], layout.plot.x1_px + 1e-9);
    EXPECT_GE(p[1], layout.plot.y0_px - 1e-9);
    EXPECT_LE(p[1], layout.plot.y1_px + 1e-9);
  }
}

TEST(Renderer, FittedWindowHoldsEverySampleAndTheFootprintWithAMargin) {
  const Renderer renderer;
  RobotTrack wander;
  wander.id = "wander";
  double x = 3, y = -2, theta = 0;
  for (int k = 0; k < 700; ++k) {
    wander.x_m.push_back(x);
    wander.y_m.push_back(y);
    wander.theta_rad.push_back(theta);
    x += 0.01 * std::cos(theta);
    y += 0.01 * std::sin(theta);
    theta += 0.02 * std::sin(0.013 * k);
  }
  const std::vector<RobotTrack> tracks = {wander, StraightTrack("line", -1, 0, 0, 4)};
  const Layout layout = renderer.layout(RenderRequest{}, tracks);
  for (const RobotTrack& t : tracks) {
    for (std::size_t k = 0; k < t.x_m.size(); ++k) {
      const auto p = layout.to_pixel(t.x_m[k], t.y_m[k]);
      EXPECT_TRUE(layout.plot.contains(p[0], p[1]));
    }
    const double reach_px = t.body_radius_m * layout.to_pixel.scale_px_per_m;
    const auto end = layout.to_pixel(t.x_m.back(), t.y_m.back());
    EXPECT_GT(end[0] - reach_px, layout.plot.x0_px + 5);
    EXPECT_LT(end[0] + reach_px, layout.plot.x1_px - 5);
    EXPECT_GT(end[1] - reach_px, layout.plot.y0_px + 5);
    EXPECT_LT(end[1] + reach_px, layout.plot.y1_px - 5);
  }
  // Grid at 1-2-5 spacing.
  const double mantissa =
      layout.grid_step_m / std::pow(10.0, std::floor(std::log10(layout.grid_step_m) + 1e-9));
  EXPECT_TRUE(std::fabs(mantissa - 1) < 1e-9 || std::fabs(mantissa - 2) < 1e-9 ||
              std::fabs(mantissa - 5) < 1e-9)
      << layout.grid_step_m;
  EXPECT_GT(layout.scale_bar_m, 0);
  EXPECT_TRUE(layout.decorations);
}

TEST(Renderer, TwoRobotsGetTwoColoursAndKeepThemWhenSelected) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 2, 0),
                                          StraightTrack("b", 0, 1, 2, 1)};
  ASSERT_NE(robot_colour(0), robot_colour(1));
  {
    const RenderRequest request;
    const Layout layout = renderer.layout(request, tracks);
    const Image image = decode_png(renderer.render_png(request, tracks));
    for (double x : {0.4, 0.8, 1.2, 1.5}) {
      for (std::size_t r = 0; r < 2; ++r) {
        const PixelPoint p = ToPixel(layout, x, static_cast<double>(r));
        ASSERT_TRUE(Free(layout, p.fx, p.fy));
        EXPECT_LE(ColourDistance(image, p.x, p.y, robot_colour(r)), 4) << "robot " << r;
      }
    }
  }
  {
    RenderRequest request;
    request.robots = std::vector<std::string>{"b"};
    const Layout layout = renderer.layout(request, tracks);
    ASSERT_EQ(layout.drawn, std::vector<std::size_t>{1});
    const Image image = decode_png(renderer.render_png(request, tracks));
    int checked_a = 0;
    for (double x : {0.4, 0.8, 1.2, 1.5}) {
      const PixelPoint pb = ToPixel(layout, x, 1);
      ASSERT_TRUE(Free(layout, pb.fx, pb.fy));
      EXPECT_LE(ColourDistance(image, pb.x, pb.y, robot_colour(1)), 4);
      const PixelPoint pa = ToPixel(layout, x, 0);
      if (Free(layout, pa.fx, pa.fy)) {
        EXPECT_TRUE(IsEmptyPixel(image, pa.x, pa.y)) << "robot a was not selected";
        ++checked_a;
      }
    }
    EXPECT_GT(checked_a, 0);
  }
}

TEST(Renderer, FootprintAtTheLastPoseHasWheelsAtTheirTrueAngles) {
  const Renderer renderer;
  RobotTrack track = StraightTrack("r1", 0, 0.5, 1, 0.5);  // arrives from the -x side
  const double theta = 0.3;
  std::fill(track.theta_rad.begin(), track.theta_rad.end(), theta);
  track.body_radius_m = 0.15;
  track.wheel_distance_m = 0.10;
  track.wheel_radius_m = 0.04;
  const std::vector<RobotTrack> tracks = {track};
  RenderRequest request;
  request.window_m = std::array<double, 4>{0.6, 0.1, 1.4, 0.9};
  const Layout layout = renderer.layout(request, tracks);
  const Image image = decode_png(renderer.render_png(request, tracks));
  const Rgb colour = robot_colour(0);
  const double cx = 1.0, cy = 0.5;
  const auto at = [&](double angle, double radius) {
    return ToPixel(layout, cx + radius * std::cos(angle), cy + radius * std::sin(angle));
  };
  const double deg = std::numbers::pi / 180;
  for (double alpha : {90 * deg, 210 * deg, 330 * deg}) {
    const double a = theta + alpha;
    const double wx = cx + 0.10 * std::cos(a), wy = cy + 0.10 * std::sin(a);
    const PixelPoint centre = ToPixel(layout, wx, wy);
    EXPECT_LE(ColourDistance(image, centre.x, centre.y, style::wheel), 4) << alpha / deg;
    // Long side (2 r_w) along the drive direction (-sin a, cos a), thin along the radial axle.
    for (double s : {-0.8, 0.8}) {
      const PixelPoint along =
          ToPixel(layout, wx - s * 0.04 * std::sin(a), wy + s * 0.04 * std::cos(a));
      EXPECT_LE(ColourDistance(image, along.x, along.y, style::wheel), 4) << alpha / deg;
      const PixelPoint across =
          ToPixel(layout, wx + s * 0.6 * 0.04 * std::cos(a), wy + s * 0.6 * 0.04 * std::sin(a));
      EXPECT_GT(ColourDistance(image, across.x, across.y, style::wheel), 40) << alpha / deg;
    }
  }
  // No wheel half-way between two wheels; the body outline is there instead.
  for (double gap : {30 * deg, 150 * deg, 270 * deg}) {
    const PixelPoint between = at(theta + gap, 0.10);
    EXPECT_GT(ColourDistance(image, between.x, between.y, style::wheel), 40) << gap / deg;
    const PixelPoint outline = at(theta + gap, 0.15);
    EXPECT_LE(NearestColourDistance(image, outline.x, outline.y, colour), 6) << gap / deg;
  }
  // The heading line points along theta, not backwards.
  const PixelPoint ahead = at(theta, 0.105);
  EXPECT_LE(NearestColourDistance(image, ahead.x, ahead.y, colour), 6);
  const PixelPoint behind = at(theta + std::numbers::pi, 0.105);
  EXPECT_GT(ColourDistance(image, behind.x, behind.y, colour), 40);
  EXPECT_GT(ColourDistance(image, behind.x, behind.y, style::background), 3)
      << "the body is filled with a light tint of the robot's colour";
}

TEST(Renderer, StartMarkerSitsOnTheFirstSample) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 2, 1)};
  const RenderRequest request;
  const Layout layout = renderer.layout(request, tracks);
  const Image image = decode_png(renderer.render_png(request, tracks));
  const PixelPoint start = ToPixel(layout, 0, 0);
  // The marker is a filled square around the first sample, with a dark edge.
  for (int dx : {-2, 0, 2}) {
    for (int dy : {-2, 0, 2}) {
      EXPECT_LE(ColourDistance(image, start.x + dx, start.y + dy, robot_colour(0)), 4);
    }
  }
  const int edge = static_cast<int>(std::floor(start.fx + 4.0));
  EXPECT_LE(ColourDistance(image, edge, start.y, style::frame), 12);
}

TEST(Renderer, SameSceneTwiceGivesIdenticalBytes) {
  const Renderer renderer;
  std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 2, 1),
                                    StraightTrack("b", 1, 1, -1, 2)};
  RenderRequest request;
  request.title = "determinism";
  const auto first = renderer.render_png(request, tracks);
  const auto second = renderer.render_png(request, tracks);
  EXPECT_EQ(first, second);
  // A second renderer (fresh state, same thread context) agrees too.
  EXPECT_EQ(Renderer().render_png(request, tracks), first);
}

TEST(Renderer, TiledDrawingMatchesOneBuffer) {
  RenderOptions small_tiles;
  small_tiles.max_tile_px = 300;  // 800 px at 2x supersampling: 6 x 6 tiles
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 2, 1),
                                          StraightTrack("b", 1, 1, -1, 2)};
  RenderTimings timings;
  const Image tiled = Renderer(small_tiles).render_image(RenderRequest{}, tracks, &timings);
  EXPECT_GT(timings.tiles, 1);
  const Image whole = Renderer().render_image(RenderRequest{}, tracks);
  ASSERT_EQ(tiled.pixels.size(), whole.pixels.size());
  std::size_t differing = 0;
  for (std::size_t i = 0; i < whole.pixels.size(); ++i) {
    if (std::abs(tiled.pixels[i] - whole.pixels[i]) > 64) ++differing;
  }
  // Only rasterisation rounding at tile seams may differ, never whole shapes.
  EXPECT_LT(differing, whole.pixels.size() / 2000);
}

TEST(Renderer, FourThreadsRenderingDifferentScenesGetTheirOwnPictures) {
  const Renderer renderer;
  constexpr int kThreads = 4;
  std::vector<std::vector<RobotTrack>> scenes(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    for (int r = 0; r <= t; ++r) {
      const double angle = 0.4 * t + 0.9 * r;
      std::string id = "t";  // built piecewise: g++ 12 warns falsely on "literal" + string&&
      id += std::to_string(t);
      id += "r";
      id += std::to_string(r);
      scenes[t].push_back(StraightTrack(id, 0, 0, 2 * std::cos(angle), 2 * std::sin(angle)));
    }
  }
  std::vector<RenderRequest> requests(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    requests[t].width_px = 400 + 60 * t;
    requests[t].height_px = 420;
  }
  // Reference pictures drawn one at a time on this thread.
  std::vector<std::vector<std::uint8_t>> expected(kThreads);
  for (int t = 0; t < kThreads; ++t) expected[t] = renderer.render_png(requests[t], scenes[t]);

  std::vector<std::vector<std::vector<std::uint8_t>>> got(kThreads);
  std::atomic<int> ready{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      renderer.prepare_thread();  // what a server's worker would do at start-up
      ready.fetch_add(1);
      while (ready.load() < kThreads) std::this_thread::yield();  // start together
      for (int i = 0; i < 3; ++i) got[t].push_back(renderer.render_png(requests[t], scenes[t]));
    });
  }
  for (auto& thread : threads) thread.join();
  for (int t = 0; t < kThreads; ++t) {
    for (const auto& png : got[t]) EXPECT_EQ(png, expected[t]) << "thread " << t;
    // And the picture is right, not merely repeatable: the last robot's colour on its line.
    const Image image = decode_png(got[t].back());
    EXPECT_EQ(image.width_px, requests[t].width_px);
    const Layout layout = renderer.layout(requests[t], scenes[t]);
    const RobotTrack& last = scenes[t].back();
    const std::size_t mid = last.x_m.size() / 2;
    const PixelPoint p = ToPixel(layout, last.x_m[mid], last.y_m[mid]);
    if (Free(layout, p.fx, p.fy)) {
      EXPECT_LE(ColourDistance(image, p.x, p.y, robot_colour(scenes[t].size() - 1)), 4);
    }
  }
}

template <typename Error>
void ExpectError(const Renderer& renderer, const RenderRequest& request,
                 const std::vector<RobotTrack>& tracks, const std::string& field,
                 RenderErrorKind kind) {
  try {
    renderer.render_png(request, tracks);
    ADD_FAILURE() << "no error for field " << field;
  } catch (const Error& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_EQ(e.kind(), kind) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << field << ": " << e.what();
  }
}

TEST(Renderer, BadSizesNameTheFieldAndOversizeIsALimit) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 1, 1)};
  RenderRequest request;
  request.width_px = 15;
  ExpectError<InvalidRequest>(renderer, request, tracks, "width", RenderErrorKind::invalid_request);
  request.width_px = 800;
  request.height_px = 0;
  ExpectError<InvalidRequest>(renderer, request, tracks, "height",
                              RenderErrorKind::invalid_request);
  request.height_px = -5;
  ExpectError<InvalidRequest>(renderer, request, tracks, "height",
                              RenderErrorKind::invalid_request);
  request.height_px = 800;
  request.width_px = 4097;
  ExpectError<LimitExceeded>(renderer, request, tracks, "width", RenderErrorKind::limit_exceeded);
  request.width_px = 800;
  request.height_px = 100000;
  ExpectError<LimitExceeded>(renderer, request, tracks, "height", RenderErrorKind::limit_exceeded);
  RenderOptions strict;
  strict.limits.max_width_px = 1000;
  request.height_px = 800;
  request.width_px = 1001;
  ExpectError<LimitExceeded>(Renderer(strict), request, tracks, "width",
                             RenderErrorKind::limit_exceeded);
}

TEST(Renderer, BadWindowsAreInvalid) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 1, 1)};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const std::array<double, 4>& window : {std::array<double, 4>{0, 0, 0, 1},
                                              {0, 0, 1, 0},
                                              {1, 0, 0, 1},
                                              {0, 1, 1, 0},
                                              {nan, 0, 1, 1},
                                              {0, 0, inf, 1},
                                              {-1e308, 0, 1e308, 1},
                                              {1e9, 0, 1e9 + 1e-9, 1}}) {
    RenderRequest request;
    request.window_m = window;
    ExpectError<InvalidRequest>(renderer, request, tracks, "window",
                                RenderErrorKind::invalid_request);
  }
}

TEST(Renderer, BadRobotsAndTracksNameTheEntry) {
  const Renderer renderer;
  std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 1, 1), StraightTrack("b", 1, 0, 0, 1)};
  RenderRequest request;
  request.robots = std::vector<std::string>{"a", "b", "zz"};
  ExpectError<UnknownRobot>(renderer, request, tracks, "robots[2]", RenderErrorKind::unknown_robot);
  request.robots = std::vector<std::string>{"b", "b"};
  ExpectError<InvalidRequest>(renderer, request, tracks, "robots[1]",
                              RenderErrorKind::invalid_request);

  RenderRequest all;
  auto with_nan = tracks;
  with_nan[1].x_m[3] = std::numeric_limits<double>::quiet_NaN();
  ExpectError<InvalidRequest>(renderer, all, with_nan, "tracks[1].x[3]",
                              RenderErrorKind::invalid_request);
  auto with_inf = tracks;
  with_inf[0].theta_rad[0] = std::numeric_limits<double>::infinity();
  ExpectError<InvalidRequest>(renderer, all, with_inf, "tracks[0].theta[0]",
                              RenderErrorKind::invalid_request);
  // A bad track that is not drawn does not stop the picture of the others.
  RenderRequest only_a;
  only_a.robots = std::vector<std::string>{"a"};
  EXPECT_NO_THROW(renderer.render_png(only_a, with_nan));

  auto ragged = tracks;
  ragged[0].y_m.pop_back();
  ExpectError<InvalidRequest>(renderer, all, ragged, "tracks[0]", RenderErrorKind::invalid_request);
  auto negative = tracks;
  negative[1].body_radius_m = -0.1;
  ExpectError<InvalidRequest>(renderer, all, negative, "tracks[1].body_radius_m",
                              RenderErrorKind::invalid_request);
  auto twice = tracks;
  twice[1].id = "a";
  ExpectError<InvalidRequest>(renderer, all, twice, "tracks[1].id",
                              RenderErrorKind::invalid_request);
}

TEST(Renderer, EmptySinglePointAndFarAwayTracksStillGiveAPicture) {
  const Renderer renderer;
  RobotTrack empty;
  empty.id = "empty";
  RobotTrack single = StraightTrack("single", 0.3, -0.2, 0.3, -0.2, 1);
  single.theta_rad[0] = 1.0;
  {
    const std::vector<RobotTrack> tracks = {empty};
    const Image image = decode_png(renderer.render_png(RenderRequest{}, tracks));
    EXPECT_EQ(image.width_px, 800);
  }
  {
    const std::vector<RobotTrack> tracks = {empty, single};
    const RenderRequest request;
    const Layout layout = renderer.layout(request, tracks);
    const Image image = decode_png(renderer.render_png(request, tracks));
    // A robot that never moved is centred, its footprint drawn at the one pose.
    const PixelPoint p =
        ToPixel(layout, 0.3 + 0.1 * std::cos(1.0 + 2.6), -0.2 + 0.1 * std::sin(1.0 + 2.6));
    EXPECT_LE(NearestColourDistance(image, p.x, p.y, robot_colour(1)), 8);
    EXPECT_GT(layout.window_m[2] - layout.window_m[0], 0.3);
  }
  {
    const std::vector<RobotTrack> tracks = {};
    EXPECT_NO_THROW(decode_png(renderer.render_png(RenderRequest{}, tracks)));
  }
  {
    // Far outside a given window, and at coordinates where a float would lose the metre.
    std::vector<RobotTrack> tracks = {StraightTrack("far", 1e7, 1e7, 1e7 + 5, 1e7 + 1),
                                      StraightTrack("huge", -1e250, 0, 1e250, 1)};
    RenderRequest request;
    request.window_m = std::array<double, 4>{-1, -1, 1, 1};
    EXPECT_NO_THROW(decode_png(renderer.render_png(request, tracks)));
    RenderRequest only_far;
    only_far.robots = std::vector<std::string>{"far"};
    const Layout fitted = renderer.layout(only_far, tracks);
    const PixelPoint mid = ToPixel(fitted, 1e7 + 2.5, 1e7 + 0.5);
    EXPECT_TRUE(fitted.plot.contains(mid.fx, mid.fy));
  }
}

// Robots leaving a common centre along arcs, like a formation spreading out.
std::vector<RobotTrack> SpreadingRobots(int robots) {
  std::vector<RobotTrack> tracks;
  for (int r = 0; r < robots; ++r) {
    RobotTrack t;
    t.id = "robot-" + std::to_string(r + 1);
    double theta = 2 * std::numbers::pi * r / robots, x = 0.3 * std::cos(theta),
           y = 0.3 * std::sin(theta);
    for (int k = 0; k < 400; ++k) {
      t.x_m.push_back(x);
      t.y_m.push_back(y);
      t.theta_rad.push_back(theta);
      x += 0.005 * std::cos(theta);
      y += 0.005 * std::sin(theta);
      theta += 0.004 * ((r % 3) - 1);
    }
    tracks.push_back(std::move(t));
  }
  return tracks;
}

TEST(Renderer, LegendNeverHidesASampleOrFootprint) {
  const Renderer renderer;
  for (int robots : {3, 16}) {
    const std::vector<RobotTrack> tracks = SpreadingRobots(robots);
    const Layout layout = renderer.layout(RenderRequest{}, tracks);
    ASSERT_GT(layout.legend.x1_px, layout.legend.x0_px) << robots << " robots";
    for (const RobotTrack& t : tracks) {
      for (std::size_t k = 0; k < t.x_m.size(); ++k) {
        const auto p = layout.to_pixel(t.x_m[k], t.y_m[k]);
        ASSERT_FALSE(layout.legend.contains(p[0], p[1])) << t.id << " sample " << k;
        ASSERT_FALSE(layout.scale_bar.contains(p[0], p[1])) << t.id << " sample " << k;
      }
    }
  }
}

TEST(Renderer, ManyRobotsAreSummarisedInTheLegend) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = SpreadingRobots(40);
  RenderRequest request;
  request.width_px = 700;
  request.height_px = 500;
  const Layout layout = renderer.layout(request, tracks);
  ASSERT_GT(layout.legend.y1_px, layout.legend.y0_px);
  EXPECT_LE(layout.legend.y1_px - layout.legend.y0_px,
            0.6 * (layout.plot.y1_px - layout.plot.y0_px) + 1);
  EXPECT_EQ(layout.drawn.size(), 40u);
  const Image image = decode_png(renderer.render_png(request, tracks));
  EXPECT_EQ(image.width_px, 700);
  // Colours repeat past the palette, so robot 18 looks like robot 1.
  EXPECT_EQ(robot_colour(palette_size()), robot_colour(0));
  EXPECT_GE(palette_size(), 16u);
}

TEST(Renderer, TinyPicturesDropDecorationsButKeepThePath) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 2, 1)};
  RenderRequest request;
  request.width_px = 64;
  request.height_px = 48;
  const Layout layout = renderer.layout(request, tracks);
  EXPECT_FALSE(layout.decorations);
  EXPECT_EQ(layout.scale_bar_m, 0);
  const Image image = decode_png(renderer.render_png(request, tracks));
  const PixelPoint p = ToPixel(layout, 1.0, 0.5);
  EXPECT_LE(ColourDistance(image, p.x, p.y, robot_colour(0)), 40);
}

TEST(Renderer, LabelsAndLegendTextAreDrawn) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("robot-with-a-name", 0, 0, 2, 1)};
  const RenderRequest request;
  const Layout layout = renderer.layout(request, tracks);
  const Image image = decode_png(renderer.render_png(request, tracks));
  const auto dark_pixels = [&](const PixelRect& r) {
    int count = 0;
    for (int y = static_cast<int>(r.y0_px); y < static_cast<int>(r.y1_px); ++y) {
      for (int x = static_cast<int>(r.x0_px); x < static_cast<int>(r.x1_px); ++x) {
        if (ColourDistance(image, x, y, style::text) <= 40) ++count;
      }
    }
    return count;
  };
  ASSERT_GT(layout.legend.x1_px, layout.legend.x0_px);
  EXPECT_GT(dark_pixels(layout.legend), 30) << "legend text";
  EXPECT_GT(dark_pixels(PixelRect{layout.plot.x0_px, layout.plot.y1_px + 2, layout.plot.x1_px,
                                  static_cast<double>(layout.height_px)}),
            30)
      << "x tick labels and title";
  EXPECT_GT(dark_pixels(PixelRect{0, layout.plot.y0_px, layout.plot.x0_px - 2, layout.plot.y1_px}),
            30)
      << "y tick labels and title";
  EXPECT_GT(dark_pixels(layout.scale_bar), 30) << "scale bar and its label";
  // The plot area is mostly empty background.
  EXPECT_TRUE(IsEmptyPixel(image, static_cast<int>(layout.plot.x0_px) + 3,
                           static_cast<int>(layout.plot.y0_px) + 3) ||
              layout.legend.contains(layout.plot.x0_px + 3, layout.plot.y0_px + 3));
}

TEST(Renderer, MissingFontAndUnbuiltBackendAreBackendErrors) {
  RenderOptions no_font;
  no_font.font_path = "/nonexistent/font.ttf";
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 1, 1)};
  try {
    Renderer(no_font).render_png(RenderRequest{}, tracks);
    FAIL() << "missing font not reported";
  } catch (const BackendError& e) {
    EXPECT_EQ(e.kind(), RenderErrorKind::backend);
    EXPECT_EQ(e.field(), "font");
  }
  RenderOptions egl;
  egl.backend = OffscreenBackend::egl_surfaceless;
  EXPECT_THROW(Renderer(egl).render_png(RenderRequest{}, tracks), BackendError);
  // The thread's default context still works after those failures.
  EXPECT_NO_THROW(Renderer().render_png(RenderRequest{}, tracks));
}

TEST(OffscreenContext, OsmesaDrawsIntoItsBufferBottomUp) {
  auto context = make_offscreen_context(32, 16);
  EXPECT_EQ(context->backend(), OffscreenBackend::osmesa);
  EXPECT_GE(context->max_size_px(), 4096);
  EXPECT_FALSE(context->renderer_name().empty());
  context->bind(32, 16);
  const RgbaView view = context->finish_and_read();
  EXPECT_EQ(view.width_px, 32);
  EXPECT_EQ(view.height_px, 16);
  EXPECT_EQ(view.row_stride_bytes, 32u * 4);
  EXPECT_EQ(available_backends().front(), OffscreenBackend::osmesa);
}

}  // namespace
}  // namespace twomr::render
