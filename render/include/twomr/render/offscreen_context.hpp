#pragma once
// An OpenGL context that draws into memory, with no window and no display server.
//
// Today's backend is OSMesa (Mesa's llvmpipe software rasteriser). Mesa 25.1 removed OSMesa, so
// nothing outside the backend's .cpp sees an OSMesa type: an EGL backend (EGL_MESA_platform_
// surfaceless + a framebuffer object + glReadPixels) can be added behind the same interface and
// chosen by make_offscreen_context(). The renderer only uses fixed-function OpenGL 1.1 (client
// vertex arrays, orthographic projection, blending, scissor), which every Mesa backend offers in
// a compatibility profile.
//
// A context is current on one thread at a time and every call below must come from the thread
// that created it (the renderer keeps one per rendering thread).
//
// twomr_render links no GL library: a backend loads its library when its first context is made
// (OSMesa: dlopen of libOSMesa.so.8), so a program that never draws never loads Mesa or LLVM.
// If the library cannot be loaded, make_offscreen_context() throws BackendError.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

namespace twomr::render {

namespace detail {
struct GlFunctions;  // the GL entry points of a backend (render/src/gl_functions.hpp)
}  // namespace detail

enum class OffscreenBackend {
  automatic,  // the first backend built into this library (today: osmesa)
  osmesa,
  egl_surfaceless,  // reserved: not built yet, make_offscreen_context() throws BackendError
};

// Pixels of the colour buffer after drawing: RGBA, 8 bits per channel, rows bottom-up (OpenGL's
// window convention; row 0 is the bottom of the viewport). Valid until the next draw, resize or
// destruction of the context that returned it.
struct RgbaView {
  const std::uint8_t* data = nullptr;
  int width_px = 0;
  int height_px = 0;
  std::size_t row_stride_bytes = 0;
};

class OffscreenContext {
 public:
  virtual ~OffscreenContext() = default;
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  // Makes the context current on the calling thread with a colour buffer of this size (reusing
  // the buffer when the size is unchanged). Throws BackendError.
  virtual void bind(int width_px, int height_px) = 0;
  // Waits until every issued GL command has finished and returns the colour buffer. Throws
  // BackendError if GL reported an error since the last bind().
  virtual RgbaView finish_and_read() = 0;

  virtual int width_px() const = 0;
  virtual int height_px() const = 0;
  virtual OffscreenBackend backend() const = 0;
  virtual std::string_view renderer_name() const = 0;  // GL_RENDERER, e.g. "llvmpipe (LLVM 15..."
  // Largest colour buffer the backend accepts in one bind() (both sides).
  virtual int max_size_px() const = 0;
  // The GL entry points to draw with while this context is current (resolved by the backend
  // when it loaded its library; for twomr_render's own use).
  virtual const detail::GlFunctions& gl() const = 0;

 protected:
  OffscreenContext() = default;
};

// The backends built into this library, in the order `automatic` tries them.
std::vector<OffscreenBackend> available_backends();
std::string_view backend_name(OffscreenBackend backend);

// Creates a context on the calling thread and binds it at the given size, loading the backend's
// library first if no context has loaded it yet (safe from several threads at once). Throws
// BackendError if the backend is not built in, its library cannot be loaded or it fails to
// create a context.
std::unique_ptr<OffscreenContext> make_offscreen_context(
    int width_px, int height_px, OffscreenBackend backend = OffscreenBackend::automatic);

}  // namespace twomr::render
