// libOSMesa is loaded by the first picture, not when the program starts: nothing is mapped until
// a context is made, two threads drawing the first pictures at once load one library and get
// the same bytes, and a library that cannot be loaded is a BackendError that names it.

#include <dlfcn.h>

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <latch>
#include <string>
#include <thread>
#include <vector>

#include "osmesa_library.hpp"
#include "render_test_util.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/render/png.hpp"
#include "twomr/render/renderer.hpp"

namespace twomr::render {
namespace {

using testing::NearestColourDistance;
using testing::StraightTrack;

// Whether libOSMesa is mapped into this process; RTLD_NOLOAD never loads it.
bool OsmesaIsLoaded() {
  void* handle = dlopen(detail::kOsmesaLibraryName, RTLD_LAZY | RTLD_NOLOAD);
  if (handle == nullptr) return false;
  dlclose(handle);
  return true;
}

int Fail(const std::string& why) {
  std::fprintf(stderr, "%s\n", why.c_str());
  return 1;
}

// Runs in a fresh process (a death-test child), so this is the process's first picture.
int FirstPicturesOnTwoThreadsAtOnce() {
  const Renderer renderer;
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 2, 1),
                                          StraightTrack("b", 0, 1, 2, -1)};
  RenderRequest request;
  request.width_px = 400;
  request.height_px = 300;
  request.title = "lazy";
  // Laying a picture out needs no OpenGL.
  const Layout layout = renderer.layout(request, tracks);
  if (OsmesaIsLoaded()) return Fail("libOSMesa was loaded before any picture was drawn");

  std::latch start(2);
  std::array<std::vector<std::uint8_t>, 2> png;
  std::array<const detail::OsmesaLibrary*, 2> library{};
  std::array<std::string, 2> error;
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) {
    threads.emplace_back([&, i] {
      start.arrive_and_wait();  // both threads reach the first context together
      try {
        png[i] = renderer.render_png(request, tracks);
        library[i] = &detail::OsmesaLibrary::instance();
      } catch (const std::exception& e) {
        error[i] = e.what();
      }
    });
  }
  for (auto& thread : threads) thread.join();
  for (int i = 0; i < 2; ++i) {
    if (!error[i].empty()) return Fail("thread " + std::to_string(i) + ": " + error[i]);
  }
  if (!OsmesaIsLoaded()) return Fail("pictures were drawn but libOSMesa is not loaded");
  if (library[0] != library[1]) return Fail("the two threads loaded two libraries");
  if (png[0] != png[1]) return Fail("the two threads drew different bytes");
  // The same picture again on this thread (its own context, the library already loaded).
  if (renderer.render_png(request, tracks) != png[0]) {
    return Fail("a picture drawn after loading differs from the first ones");
  }
  // And it is the picture asked for: the size, and the first robot's colour where its path
  // crosses the middle of the plot.
  const Image image = decode_png(png[0]);
  if (image.width_px != 400 || image.height_px != 300) return Fail("wrong picture size");
  const auto mid = layout.to_pixel(1.0, 0.5);
  if (NearestColourDistance(image, static_cast<int>(mid[0]), static_cast<int>(mid[1]),
                            robot_colour(0)) > 4) {
    return Fail("the first robot's path is not drawn at its middle");
  }
  return 0;
}

TEST(OsmesaLoading, FirstPicturesOnTwoThreadsAtOnceLoadOneLibrary) {
  // "threadsafe" re-executes this test binary for the child, so the child starts with nothing
  // loaded whatever the tests before this one drew.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::exit(FirstPicturesOnTwoThreadsAtOnce()), ::testing::ExitedWithCode(0), "");
}

TEST(OsmesaLoading, ALibraryThatCannotBeLoadedIsABackendErrorNamingIt) {
  try {
    detail::OsmesaLibrary missing("libtwomr-no-such-osmesa.so.8");
    FAIL() << "a missing library was loaded";
  } catch (const BackendError& e) {
    EXPECT_EQ(e.field(), "osmesa");
    const std::string message = e.what();
    EXPECT_NE(message.find("cannot load libtwomr-no-such-osmesa.so.8"), std::string::npos)
        << message;
    EXPECT_NE(message.find("libosmesa6"), std::string::npos) << message;
  }
  // A library that loads but is not OSMesa (zlib, which libpng already brought in) is refused
  // by the first entry point it lacks.
  try {
    detail::OsmesaLibrary not_osmesa("libz.so.1");
    FAIL() << "zlib was taken for OSMesa";
  } catch (const BackendError& e) {
    EXPECT_EQ(e.field(), "osmesa");
    EXPECT_NE(std::string(e.what()).find("has no OSMesaCreateContextExt"), std::string::npos)
        << e.what();
  }
  // The real library still loads and draws after those failures.
  const std::vector<RobotTrack> tracks = {StraightTrack("a", 0, 0, 1, 1)};
  EXPECT_EQ(decode_png(Renderer().render_png(RenderRequest{}, tracks)).width_px, 800);
}

}  // namespace
}  // namespace twomr::render
