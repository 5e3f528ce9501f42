// What a scene adds to the tracks, checked on the pixels: the odometry track dashed in the
// robot's colour, waypoints as open circles, the world (arena, walls, discs, polygons) drawn and
// inside the fitted view; the legend and scale bar on no drawn pixel even where every corner is
// taken, their markers drawn as the plot draws them; the title; a canvas side chosen from the
// scene's aspect; and bad worlds named by field.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "render_test_util.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace twomr::render {
namespace {

using testing::ColourDistance;
using testing::IsEmptyPixel;
using testing::NearestColourDistance;
using testing::StraightTrack;

std::array<int, 2> PixelOf(const Layout& layout, double x_m, double y_m) {
  const auto p = layout.to_pixel(x_m, y_m);
  return {static_cast<int>(std::floor(p[0])), static_cast<int>(std::floor(p[1]))};
}

// Points every quarter pixel along the polyline, in image pixels.
std::vector<std::array<double, 2>> AlongPolyline(const Layout& layout, const std::vector<double>& xs,
                                                 const std::vector<double>& ys) {
  std::vector<std::array<double, 2>> out;
  for (std::size_t k = 0; k + 1 < xs.size(); ++k) {
    const auto a = layout.to_pixel(xs[k], ys[k]), b = layout.to_pixel(xs[k + 1], ys[k + 1]);
    const int steps = std::max(1, static_cast<int>(std::ceil(4 * std::hypot(b[0] - a[0], b[1] - a[1]))));
    for (int s = 0; s < steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      out.push_back({a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])});
    }
  }
  return out;
}

// Whether a box grown by `by` px holds the point.
bool Near(const PixelRect& r, std::array<double, 2> p, double by) {
  if (!(r.x1_px > r.x0_px)) return false;
  return p[0] >= r.x0_px - by && p[0] < r.x1_px + by && p[1] >= r.y0_px - by && p[1] < r.y1_px + by;
}

TEST(Scene, OdometryIsDashedInTheRobotsColourBesideTheSolidTruePath) {
  const Renderer renderer;
  Scene scene;
  RobotTrack t = StraightTrack("r1", 0, 0, 2, 0);
  // The encoders think the robot drifted 0.4 m to the left over the run.
  for (std::size_t k = 0; k < t.x_m.size(); ++k) {
    t.odometry_x_m.push_back(t.x_m[k]);
    t.odometry_y_m.push_back(0.2 * t.x_m[k]);
  }
  scene.tracks.push_back(t);
  const RenderRequest request;
  const Layout layout = renderer.layout(request, scene);
  const Image image = decode_png(renderer.render_png(request, scene));
  const Rgb colour = robot_colour(0);
  // Along the middle of the odometry line (away from the shared start and the footprint): some
  // pixels in the robot's colour (dashes), some empty (gaps), nothing else.
  int on = 0, off = 0, total = 0;
  for (double x = 0.5; x <= 1.5; x += 0.002) {
    const auto p = PixelOf(layout, x, 0.2 * x);
    ++total;
    if (ColourDistance(image, p[0], p[1], colour) <= 40) ++on;
    if (IsEmptyPixel(image, p[0], p[1])) ++off;
  }
  EXPECT_GT(on, total / 3) << "dashes";
  EXPECT_GT(off, total / 5) << "gaps";
  EXPECT_GT(on + off, total * 4 / 5) << "the rest are the dashes' anti-aliased ends";
  // The true path beside it is solid.
  for (double x = 0.5; x <= 1.5; x += 0.002) {
    const auto p = PixelOf(layout, x, 0.0);
    ASSERT_LE(ColourDistance(image, p[0], p[1], colour), 40) << "x = " << x;
  }
  // The fitted view holds the odometry's end too.
  EXPECT_GE(layout.window_m[3], 0.4);
}

TEST(Scene, WaypointsAreOpenCirclesInTheRobotsColourWithAHeadingTick) {
  const Renderer renderer;
  Scene scene;
  RobotTrack t = StraightTrack("r1", 0, 0, 2, 0);
  t.waypoints = {{0.5, 0.6, std::nullopt}, {1.5, 0.6, std::numbers::pi / 2}};
  scene.tracks.push_back(t);
  scene.tracks.push_back(StraightTrack("r2", 0, -0.5, 2, -0.5));
  const RenderRequest request;
  const Layout layout = renderer.layout(request, scene);
  const Image image = decode_png(renderer.render_png(request, scene));
  const double u = 1.0;  // 800 px picture: line widths at their nominal size
  for (const Waypoint& w : scene.tracks[0].waypoints) {
    const auto c = layout.to_pixel(w.x_m, w.y_m);
    // The centre is empty (an open circle); the ring at 4.5 px has the robot's colour all round.
    EXPECT_TRUE(IsEmptyPixel(image, static_cast<int>(c[0]), static_cast<int>(c[1])));
    for (int k = 0; k < 8; ++k) {
      const double a = k * std::numbers::pi / 4 + 0.3;
      const int x = static_cast<int>(std::floor(c[0] + 4.5 * u * std::cos(a)));
      const int y = static_cast<int>(std::floor(c[1] + 4.5 * u * std::sin(a)));
      EXPECT_LE(NearestColourDistance(image, x, y, robot_colour(0)), 60) << "angle " << a;
    }
  }
  // The second waypoint asks for heading +y: a tick above the ring (image y up), none below.
  const auto c = layout.to_pixel(1.5, 0.6);
  EXPECT_LE(NearestColourDistance(image, static_cast<int>(c[0]), static_cast<int>(c[1] - 7.5 * u), robot_colour(0)), 40);
  EXPECT_TRUE(IsEmptyPixel(image, static_cast<int>(c[0]), static_cast<int>(c[1] + 7.5 * u)));
  // The legend explains the waypoint marker.
  EXPECT_GT(layout.legend.y1_px - layout.legend.y0_px, 0);
}

World SampleWorld() {
  World world;
  world.arena_m = std::array<double, 4>{-1.0, -1.0, 3.0, 2.0};
  world.walls.push_back({"divider", {0.5, -0.8}, {0.5, 0.2}});
  world.discs.push_back({"pillar", {2.2, 1.3}, 0.3});
  // An L: the notch at its top-right is outside it.
  world.polygons.push_back(
      {"ell", {{-0.8, 0.6}, {0.2, 0.6}, {0.2, 0.8}, {-0.6, 0.8}, {-0.6, 1.6}, {-0.8, 1.6}}});
  return world;
}

TEST(Scene, WorldIsDrawnUnderThePathsAndTheFittedViewHoldsIt) {
  const Renderer renderer;
  Scene scene;
  scene.tracks.push_back(StraightTrack("r1", 1.0, 0.0, 1.5, 0.5));
  scene.world = SampleWorld();
  const RenderRequest request;
  const Layout layout = renderer.layout(request, scene);
  EXPECT_LE(layout.window_m[0], -1.0);
  EXPECT_LE(layout.window_m[1], -1.0);
  EXPECT_GE(layout.window_m[2], 3.0);
  EXPECT_GE(layout.window_m[3], 2.0);
  const Image image = decode_png(renderer.render_png(request, scene));
  const auto at = [&](double x, double y) { return PixelOf(layout, x, y); };
  // Obstacles filled: the disc's centre, the L's two arms; its notch is not filled.
  for (auto [x, y] : {std::pair{2.2, 1.3}, {-0.1, 0.7}, {-0.7, 1.2}}) {
    const auto p = at(x, y);
    EXPECT_LE(ColourDistance(image, p[0], p[1], style::obstacle), 3) << x << ", " << y;
  }
  const auto notch = at(-0.2, 1.2);
  EXPECT_TRUE(IsEmptyPixel(image, notch[0], notch[1]));
  // Outlines, the wall and the arena's bounds in the wall colour.
  for (auto [x, y] : {std::pair{2.5, 1.3}, {0.5, -0.3}, {1.0, -1.0}, {3.0, 0.5}, {-1.0, 0.0}, {1.0, 2.0}}) {
    const auto p = at(x, y);
    EXPECT_LE(NearestColourDistance(image, p[0], p[1], style::wall), 30) << x << ", " << y;
  }
  // Paths are drawn over the world: a path across the disc shows its colour there.
  Scene across = scene;
  across.tracks[0] = StraightTrack("r1", 1.6, 1.3, 2.8, 1.3);
  const Layout layout2 = renderer.layout(request, across);
  const Image image2 = decode_png(renderer.render_png(request, across));
  const auto p = PixelOf(layout2, 2.2, 1.3);
  EXPECT_LE(ColourDistance(image2, p[0], p[1], robot_colour(0)), 40);
}

// Wheels spinning against a wall dead-reckon far through it: with a world the view stays on the
// world and the paths, the odometry drawn up to the plot's edge; without one it is fitted too.
TEST(Scene, WithAWorldTheOdometryDoesNotWidenTheView) {
  const Renderer renderer;
  Scene scene;
  RobotTrack t = StraightTrack("r1", 1.0, 0.0, 1.5, 0.5);
  // The robot believes it drove 30 m along y = 0.
  for (std::size_t k = 0; k < t.x_m.size(); ++k) {
    t.odometry_x_m.push_back(1.0 + 30.0 * static_cast<double>(k) / static_cast<double>(t.x_m.size() - 1));
    t.odometry_y_m.push_back(0.0);
  }
  scene.tracks.push_back(t);
  scene.world = SampleWorld();
  const RenderRequest request;
  const Layout layout = renderer.layout(request, scene);
  EXPECT_LT(layout.window_m[2], 3.5) << "the arena ends at x = 3 m";
  EXPECT_TRUE(testing::WindowHoldsWorld(layout, scene.world));
  const Image image = decode_png(renderer.render_png(request, scene));
  // Beyond the arena's side the odometry runs dashed to the plot's edge.
  int on = 0, total = 0;
  for (double x = 3.1; x < layout.window_m[2] - 0.02; x += 0.002) {
    const auto p = PixelOf(layout, x, 0.0);
    ++total;
    on += ColourDistance(image, p[0], p[1], robot_colour(0)) <= 40 ? 1 : 0;
  }
  ASSERT_GT(total, 50);
  EXPECT_GT(on, total / 3);
  Scene bare = scene;
  bare.world = World{};
  EXPECT_GE(renderer.layout(request, bare).window_m[2], 31.0);
}

// Robots whose paths cut across every corner of the view and across it, so no corner is free;
// the paths have few samples, so that their segments, not their samples, cross the corners
// (the octagon's corners are 0.7 m from the view's).
Scene CrowdedCorners() {
  Scene scene;
  RobotTrack loop;
  loop.id = "loop";
  loop.x_m = {0.7, 3.3, 4.0, 4.0, 3.3, 0.7, 0.0, 0.0, 0.7};
  loop.y_m = {0.0, 0.0, 0.7, 3.3, 4.0, 4.0, 3.3, 0.7, 0.0};
  loop.theta_rad.assign(loop.x_m.size(), 0.0);
  scene.tracks.push_back(loop);
  RobotTrack cross;
  cross.id = "cross";
  cross.x_m = {4.0, 0.0};
  cross.y_m = {0.0, 4.0};
  cross.theta_rad = {0.0, 0.0};
  scene.tracks.push_back(cross);
  return scene;
}

// Every pixel within the stroke of each path, and each footprint's disc, lies outside the legend
// and the scale bar, and the path's pixels show the robot's colour (nothing covers them) except
// where the scene itself draws over them: other paths, the start markers and footprints.
void ExpectNothingCovered(const Renderer& renderer, const RenderRequest& request, const Scene& scene,
                          const std::string& what) {
  const Layout layout = renderer.layout(request, scene);
  const Image image = decode_png(renderer.render_png(request, scene));
  ASSERT_GT(layout.legend.x1_px, layout.legend.x0_px) << what << ": a legend";
  const double half = 0.5 * layout.path_width_px;
  std::vector<std::array<double, 2>> markers;
  for (const RobotTrack& t : scene.tracks) {
    markers.push_back(layout.to_pixel(t.x_m.front(), t.y_m.front()));
    markers.push_back(layout.to_pixel(t.x_m.back(), t.y_m.back()));
  }
  const double marker_reach = 30;  // px: footprints at this scale and the start squares
  for (std::size_t d = 0; d < scene.tracks.size(); ++d) {
    const RobotTrack& t = scene.tracks[d];
    // Pixels near the paths drawn after this one.
    std::vector<char> later(static_cast<std::size_t>(layout.width_px) * layout.height_px, 0);
    const int reach = static_cast<int>(std::ceil(3 * half));
    for (std::size_t e = d + 1; e < scene.tracks.size(); ++e) {
      for (const auto& q : AlongPolyline(layout, scene.tracks[e].x_m, scene.tracks[e].y_m)) {
        for (int dy = -reach; dy <= reach; ++dy) {
          for (int dx = -reach; dx <= reach; ++dx) {
            const int x = static_cast<int>(q[0]) + dx, y = static_cast<int>(q[1]) + dy;
            if (x >= 0 && y >= 0 && x < layout.width_px && y < layout.height_px) {
              later[static_cast<std::size_t>(y) * layout.width_px + x] = 1;
            }
          }
        }
      }
    }
    const auto drawn_over = [&](std::array<double, 2> p) {
      for (const auto& m : markers) {
        if (std::hypot(p[0] - m[0], p[1] - m[1]) < marker_reach) return true;
      }
      return later[static_cast<std::size_t>(p[1]) * layout.width_px + static_cast<std::size_t>(p[0])] != 0;
    };
    for (const auto& p : AlongPolyline(layout, t.x_m, t.y_m)) {
      ASSERT_FALSE(Near(layout.legend, p, half)) << what << ": " << t.id << " under the legend";
      ASSERT_FALSE(Near(layout.scale_bar, p, half)) << what << ": " << t.id << " under the scale bar";
      if (!layout.plot.contains(p[0], p[1]) || drawn_over(p)) continue;
      ASSERT_LE(NearestColourDistance(image, static_cast<int>(p[0]), static_cast<int>(p[1]),
                                      robot_colour(d)), 60)
          << what << ": " << t.id << " at " << p[0] << ", " << p[1];
    }
    const auto c = layout.to_pixel(t.x_m.back(), t.y_m.back());
    const double r = t.body_radius_m * layout.to_pixel.scale_px_per_m;
    for (const PixelRect& box : {layout.legend, layout.scale_bar}) {
      if (!(box.x1_px > box.x0_px)) continue;
      const double dx = std::max({box.x0_px - c[0], 0.0, c[0] - box.x1_px});
      const double dy = std::max({box.y0_px - c[1], 0.0, c[1] - box.y1_px});
      EXPECT_GT(std::hypot(dx, dy), r) << what << ": " << t.id << "'s footprint";
    }
  }
}

TEST(Scene, LegendAndScaleBarCoverNoPathEvenWhenEveryCornerIsTaken) {
  const Renderer renderer;
  const Scene scene = CrowdedCorners();
  ExpectNothingCovered(renderer, RenderRequest{}, scene, "crowded corners");
  // The scene is one where counting samples is not enough: a legend-sized box in the plot's
  // top-right corner holds no sample, yet the octagon's edge crosses it.
  const Layout layout = renderer.layout(RenderRequest{}, scene);
  EXPECT_GT(layout.scale_bar_m, 0);
  const double w = layout.legend.x1_px - layout.legend.x0_px, h = layout.legend.y1_px - layout.legend.y0_px;
  const double inset = std::round(0.6 * layout.font_px);
  const PixelRect top_right{layout.plot.x1_px - inset - w, layout.plot.y0_px + inset,
                            layout.plot.x1_px - inset, layout.plot.y0_px + inset + h};
  bool sample_inside = false, path_inside = false;
  for (const RobotTrack& t : scene.tracks) {
    for (std::size_t k = 0; k < t.x_m.size(); ++k) {
      const auto p = layout.to_pixel(t.x_m[k], t.y_m[k]);
      sample_inside = sample_inside || top_right.contains(p[0], p[1]);
    }
    for (const auto& p : AlongPolyline(layout, t.x_m, t.y_m)) path_inside = path_inside || top_right.contains(p[0], p[1]);
  }
  EXPECT_FALSE(sample_inside);
  EXPECT_TRUE(path_inside);
  RenderRequest wide;
  wide.width_px = 900;
  wide.height_px = 500;
  ExpectNothingCovered(renderer, wide, scene, "900 x 500");
}

TEST(Scene, LegendGoesOutsideWhenTheSceneLeavesNoRoomInside) {
  const Renderer renderer;
  // A zig-zag every 0.1 m over the whole view: nowhere inside is free.
  Scene scene;
  RobotTrack t;
  t.id = "sweep";
  for (int k = 0; k <= 40; ++k) {
    t.x_m.push_back(k % 2 == 0 ? 0.0 : 4.0);
    t.y_m.push_back(0.1 * k);
    t.theta_rad.push_back(0.0);
  }
  scene.tracks.push_back(t);
  const Layout layout = renderer.layout(RenderRequest{}, scene);
  EXPECT_TRUE(layout.legend_outside);
  EXPECT_TRUE(layout.legend.x0_px >= layout.plot.x1_px || layout.legend.y0_px >= layout.plot.y1_px);
  EXPECT_LE(layout.legend.x1_px, layout.width_px);
  EXPECT_LE(layout.legend.y1_px, layout.height_px);
  ExpectNothingCovered(renderer, RenderRequest{}, scene, "zig-zag");
}

TEST(Scene, LegendAvoidsTheWorldToo) {
  const Renderer renderer;
  Scene scene;
  scene.tracks.push_back(StraightTrack("r1", 0.2, 0.2, 0.8, 0.8));
  // Obstacles in the top-right and bottom-left corners of the fitted view.
  scene.world.polygons.push_back({"block", {{2.0, 2.0}, {4.0, 2.0}, {4.0, 4.0}, {2.0, 4.0}}});
  scene.world.discs.push_back({"round", {-2.0, -2.0}, 1.5});
  const Layout layout = renderer.layout(RenderRequest{}, scene);
  ASSERT_GT(layout.legend.x1_px, layout.legend.x0_px);
  const auto block0 = layout.to_pixel(2.0, 4.0), block1 = layout.to_pixel(4.0, 2.0);
  const PixelRect block{block0[0], block0[1], block1[0], block1[1]};
  EXPECT_FALSE(layout.legend.x0_px < block.x1_px && block.x0_px < layout.legend.x1_px &&
               layout.legend.y0_px < block.y1_px && block.y0_px < layout.legend.y1_px);
  const auto centre = layout.to_pixel(-2.0, -2.0);
  const double r = 1.5 * layout.to_pixel.scale_px_per_m;
  for (const PixelRect& box : {layout.legend, layout.scale_bar}) {
    if (!(box.x1_px > box.x0_px)) continue;
    const double dx = std::max({box.x0_px - centre[0], 0.0, centre[0] - box.x1_px});
    const double dy = std::max({box.y0_px - centre[1], 0.0, centre[1] - box.y1_px});
    EXPECT_GT(std::hypot(dx, dy), r);
  }
}

// Pixels in the legend box close to a colour.
int LegendPixels(const Image& image, const Layout& layout, Rgb colour, int tolerance) {
  int count = 0;
  for (int y = static_cast<int>(layout.legend.y0_px); y < static_cast<int>(layout.legend.y1_px); ++y) {
    for (int x = static_cast<int>(layout.legend.x0_px); x < static_cast<int>(layout.legend.x1_px); ++x) {
      if (ColourDistance(image, x, y, colour) <= tolerance) ++count;
    }
  }
  return count;
}

TEST(Scene, LegendMarkersLookLikeTheOnesDrawn) {
  const Renderer renderer;
  // One robot: the markers take its colour; the footprint marker has the three dark wheels.
  {
    RobotTrack t = StraightTrack("r1", 0, 0, 2, 1);
    t.x_m.back() = 2.0;
    const std::vector<RobotTrack> tracks = {t};
    const Layout layout = renderer.layout(RenderRequest{}, tracks);
    const Image image = decode_png(renderer.render_png(RenderRequest{}, tracks));
    ASSERT_GT(layout.legend.x1_px, layout.legend.x0_px);
    EXPECT_GT(LegendPixels(image, layout, style::wheel, 12), 6) << "wheels in the footprint marker";
    EXPECT_GT(LegendPixels(image, layout, style::frame, 12), 6) << "the start marker's dark edge";
    // The swatch line alone has about swatch_w x 2 pixels of the colour; the filled start marker
    // and the footprint marker add to that.
    const int swatch = static_cast<int>(2 * layout.font_px * layout.path_width_px);
    EXPECT_GT(LegendPixels(image, layout, robot_colour(0), 20), swatch + 20);
  }
  // Several robots: neutral grey markers, still with wheels.
  {
    const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 2, 1), StraightTrack("b", 0, 1, 2, 0)};
    const Layout layout = renderer.layout(RenderRequest{}, tracks);
    const Image image = decode_png(renderer.render_png(RenderRequest{}, tracks));
    EXPECT_GT(LegendPixels(image, layout, style::legend_marker, 6), 20);
    EXPECT_GT(LegendPixels(image, layout, style::wheel, 12), 6);
  }
}

int DarkPixels(const Image& image, const PixelRect& r) {
  int count = 0;
  for (int y = std::max(0, static_cast<int>(r.y0_px)); y < static_cast<int>(r.y1_px); ++y) {
    for (int x = std::max(0, static_cast<int>(r.x0_px)); x < static_cast<int>(r.x1_px); ++x) {
      if (ColourDistance(image, x, y, style::text) <= 60) ++count;
    }
  }
  return count;
}

TEST(Scene, TitleIsDrawnAboveThePlot) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 2, 1)};
  RenderRequest titled;
  titled.title = "Square path at 0.3 m/s";
  const Layout with = renderer.layout(titled, tracks);
  const Layout without = renderer.layout(RenderRequest{}, tracks);
  EXPECT_GT(with.plot.y0_px, without.plot.y0_px) << "room is made for the title";
  const Image a = decode_png(renderer.render_png(titled, tracks));
  const Image b = decode_png(renderer.render_png(RenderRequest{}, tracks));
  EXPECT_GT(DarkPixels(a, PixelRect{with.plot.x0_px, 0, with.plot.x1_px, with.plot.y0_px - 2}), 60);
  EXPECT_EQ(DarkPixels(b, PixelRect{without.plot.x0_px, 0, without.plot.x1_px, without.plot.y0_px - 2}), 0);
}

TEST(Scene, OneGivenSideLetsTheSceneChooseTheOther) {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("r1", 0, 0, 4, 1)};
  RenderRequest request;
  request.window_m = std::array<double, 4>{0.0, 0.0, 4.0, 1.0};
  request.height_px = 400;
  request.canvas = RenderRequest::Canvas::width_from_scene;
  const Layout wide = renderer.layout(request, tracks);
  EXPECT_EQ(wide.height_px, 400);
  EXPECT_GT(wide.width_px, 3 * 300);
  // The plot has the window's aspect: the window is shown as asked, widened by under a pixel.
  const double px = 1.0 / wide.to_pixel.scale_px_per_m;
  EXPECT_NEAR(wide.window_m[0], 0.0, px);
  EXPECT_NEAR(wide.window_m[2], 4.0, px);
  EXPECT_NEAR(wide.window_m[1], 0.0, px);
  EXPECT_NEAR(wide.window_m[3], 1.0, px);
  const Image image = decode_png(renderer.render_png(request, tracks));
  EXPECT_EQ(image.width_px, wide.width_px);
  EXPECT_EQ(image.height_px, 400);

  // A tall window with only the width given.
  request.window_m = std::array<double, 4>{0.0, 0.0, 1.0, 2.0};
  request.width_px = 300;
  request.canvas = RenderRequest::Canvas::height_from_scene;
  const Layout tall = renderer.layout(request, tracks);
  EXPECT_EQ(tall.width_px, 300);
  const double plot_aspect = (tall.plot.y1_px - tall.plot.y0_px) / (tall.plot.x1_px - tall.plot.x0_px);
  EXPECT_NEAR(plot_aspect, 2.0, 0.02);
  EXPECT_EQ(decode_png(renderer.render_png(request, tracks)).height_px, tall.height_px);

  // Past the size limit the chosen side stops at it; with both sides given nothing changes.
  request.window_m = std::array<double, 4>{0.0, 0.0, 100.0, 1.0};
  request.height_px = 800;
  request.canvas = RenderRequest::Canvas::width_from_scene;
  EXPECT_EQ(renderer.layout(request, tracks).width_px, RenderLimits{}.max_width_px);
  request.canvas = RenderRequest::Canvas::as_given;
  request.width_px = 640;
  const Layout given = renderer.layout(request, tracks);
  EXPECT_EQ(given.width_px, 640);
  EXPECT_EQ(given.height_px, 800);
}

TEST(Scene, SameSceneTwiceGivesIdenticalBytes) {
  const Renderer renderer;
  Scene scene = CrowdedCorners();
  scene.world = SampleWorld();
  scene.tracks[0].odometry_x_m = {0.0, 3.9, 4.1};
  scene.tracks[0].odometry_y_m = {0.0, 0.1, 4.2};
  scene.tracks[1].waypoints = {{1.0, 1.0, 0.5}, {2.0, 2.0, std::nullopt}};
  RenderRequest request;
  request.title = "twice";
  EXPECT_EQ(renderer.render_png(request, scene), renderer.render_png(request, scene));
}

TEST(Scene, BadWorldsAndTrackExtrasNameTheField) {
  const Renderer renderer;
  const auto field_of = [&](const Scene& scene) -> std::string {
    try {
      renderer.layout(RenderRequest{}, scene);
    } catch (const InvalidRequest& e) {
      return e.field();
    }
    return "(accepted)";
  };
  Scene base;
  base.tracks.push_back(StraightTrack("r1", 0, 0, 1, 0));
  Scene s = base;
  s.world.arena_m = std::array<double, 4>{1.0, 0.0, 0.0, 1.0};
  EXPECT_EQ(field_of(s), "world.arena");
  s = base;
  s.world.walls.push_back({"ok", {0, 0}, {1, 0}});
  s.world.walls.push_back({"bad", {0, 0}, {std::nan(""), 0}});
  EXPECT_EQ(field_of(s), "world.walls[1]");
  s = base;
  s.world.discs.push_back({"flat", {0, 0}, 0.0});
  EXPECT_EQ(field_of(s), "world.discs[0]");
  s = base;
  s.world.polygons.push_back({"line", {{0, 0}, {1, 1}}});
  EXPECT_EQ(field_of(s), "world.polygons[0]");
  s = base;
  s.world.polygons.push_back({"tri", {{0, 0}, {1, 0}, {0, INFINITY}}});
  EXPECT_EQ(field_of(s), "world.polygons[0].corners[2]");
  s = base;
  s.tracks[0].odometry_x_m = {0.0, 1.0};
  s.tracks[0].odometry_y_m = {0.0};
  EXPECT_EQ(field_of(s), "tracks[0].odometry_y");
  s = base;
  s.tracks[0].odometry_x_m = {0.0, 1.0};
  s.tracks[0].odometry_y_m = {0.0, std::nan("")};
  EXPECT_EQ(field_of(s), "tracks[0].odometry_y[1]");
  s = base;
  s.tracks[0].waypoints = {{0, 0, std::nullopt}, {1, 0, std::nan("")}};
  EXPECT_EQ(field_of(s), "tracks[0].waypoints[1]");
}

}  // namespace
}  // namespace twomr::render
