// Timing of top-view pictures: 800 x 800 px, 16 robots x 1000 samples each (the size sim.render
// is expected to serve), split into the renderer's stages, plus a sweep of PNG compression levels
// and row filters on that picture (how the default in png.hpp was chosen).
//
//   build-render/bench/bench_render --benchmark_counters_tabular=true
//
// "Time" is wall-clock and the stage counters are wall-clock too. For the whole-picture
// benchmarks "CPU" is the process's CPU time (all threads: llvmpipe rasterises on its own), which
// is the figure to trust on a loaded machine, where wall-clock time includes waiting for a core.

#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace {

using twomr::render::Image;
using twomr::render::PngFilter;
using twomr::render::PngOptions;
using twomr::render::Renderer;
using twomr::render::RenderOptions;
using twomr::render::RenderRequest;
using twomr::render::RenderTimings;
using twomr::render::RobotTrack;

// 16 robots of the paper's geometry driving different curves (arcs, spirals, lemniscates),
// integrated from body-frame velocities like a real run, sampled every 10 ms for 10 s.
std::vector<RobotTrack> MakeScene(int robots, int samples) {
  std::vector<RobotTrack> tracks;
  const double dt_s = 0.01;
  for (int r = 0; r < robots; ++r) {
    RobotTrack track;
    track.id = "robot-" + std::to_string(r + 1);
    track.wheel_distance_m = 0.05;
    track.wheel_radius_m = 0.04;
    track.body_radius_m = 0.09;
    double x = 0.6 * std::cos(2 * std::numbers::pi * r / robots);
    double y = 0.6 * std::sin(2 * std::numbers::pi * r / robots);
    double theta = 2 * std::numbers::pi * r / robots;
    for (int k = 0; k < samples; ++k) {
      track.x_m.push_back(x);
      track.y_m.push_back(y);
      track.theta_rad.push_back(theta);
      const double t = k * dt_s;
      const double vx = 0.25 + 0.05 * std::sin(0.7 * t + r);           // body forward (m/s)
      const double vy = 0.08 * std::cos(0.5 * t + 0.3 * r);            // body left (m/s)
      const double omega = 0.6 * std::sin(0.2 * t * (1 + r % 4) + r);  // yaw rate (rad/s)
      x += (std::cos(theta) * vx - std::sin(theta) * vy) * dt_s;
      y += (std::sin(theta) * vx + std::cos(theta) * vy) * dt_s;
      theta += omega * dt_s;
    }
    tracks.push_back(std::move(track));
  }
  return tracks;
}

const std::vector<RobotTrack>& Scene() {
  static const std::vector<RobotTrack> scene = MakeScene(16, 1000);
  return scene;
}

RenderRequest Request800() {
  RenderRequest request;
  request.width_px = 800;
  request.height_px = 800;
  request.title = "16 robots, 1000 samples each";
  return request;
}

void ReportStages(benchmark::State& state, const RenderTimings& sum, std::size_t png_bytes) {
  const double n = static_cast<double>(state.iterations());
  state.counters["geometry_ms"] = sum.geometry_ms / n;
  state.counters["draw_ms"] = sum.draw_ms / n;
  state.counters["readback_ms"] = sum.readback_ms / n;
  state.counters["text_ms"] = sum.text_ms / n;
  state.counters["encode_ms"] = sum.encode_ms / n;
  if (png_bytes > 0) state.counters["png_bytes"] = static_cast<double>(png_bytes);
}

void Accumulate(RenderTimings& sum, const RenderTimings& t) {
  sum.geometry_ms += t.geometry_ms;
  sum.draw_ms += t.draw_ms;
  sum.readback_ms += t.readback_ms;
  sum.text_ms += t.text_ms;
  sum.encode_ms += t.encode_ms;
}

// The whole picture, as sim.render produces it.
void BM_RenderPng800(benchmark::State& state) {
  const Renderer renderer;
  const RenderRequest request = Request800();
  renderer.render_png(request, Scene());  // first use creates the thread's context and font
  RenderTimings sum;
  std::size_t bytes = 0;
  for (auto _ : state) {
    RenderTimings t;
    auto png = renderer.render_png(request, Scene(), &t);
    bytes = png.size();
    benchmark::DoNotOptimize(png.data());
    Accumulate(sum, t);
  }
  ReportStages(state, sum, bytes);
}
BENCHMARK(BM_RenderPng800)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime()
    ->MinTime(2.0);

// Pixels only (no PNG), at supersample 1..3, to show what anti-aliasing costs.
void BM_RenderImage800(benchmark::State& state) {
  RenderOptions options;
  options.supersample = static_cast<int>(state.range(0));
  const Renderer renderer(options);
  const RenderRequest request = Request800();
  renderer.render_image(request, Scene());
  RenderTimings sum;
  for (auto _ : state) {
    RenderTimings t;
    Image image = renderer.render_image(request, Scene(), &t);
    benchmark::DoNotOptimize(image.pixels.data());
    Accumulate(sum, t);
  }
  ReportStages(state, sum, 0);
}
BENCHMARK(BM_RenderImage800)
    ->ArgName("supersample")
    ->DenseRange(1, 3)
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

const Image& Picture() {
  static const Image image = Renderer().render_image(Request800(), Scene());
  return image;
}

// PNG encoding of the 800 x 800 picture: zlib level (arg 0) x row filter (arg 1: 0 adaptive,
// 1 none, 2 sub, 3 up, 4 paeth).
void BM_EncodePng(benchmark::State& state) {
  PngOptions options;
  options.compression_level = static_cast<int>(state.range(0));
  options.filter = static_cast<PngFilter>(state.range(1));
  const Image& image = Picture();
  std::size_t bytes = 0;
  for (auto _ : state) {
    auto png = twomr::render::encode_png(image, options);
    bytes = png.size();
    benchmark::DoNotOptimize(png.data());
  }
  state.counters["png_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodePng)
    ->ArgNames({"level", "filter"})
    ->ArgsProduct({{1, 2, 3, 4, 5, 6, 7, 8, 9},
                   {static_cast<int>(PngFilter::none), static_cast<int>(PngFilter::adaptive)}})
    ->ArgsProduct({{1, 3, 6},
                   {static_cast<int>(PngFilter::sub), static_cast<int>(PngFilter::up),
                    static_cast<int>(PngFilter::paeth)}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
