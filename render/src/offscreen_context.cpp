// Backend choice for off-screen OpenGL contexts, and the OSMesa backend.
//
// OSMesa renders into a buffer the caller owns; with llvmpipe, contexts on different threads are
// independent (each has its own rasteriser scene), which is what lets the renderer keep one
// context per thread. OSMESA_Y_UP is left at its default (rows bottom-up), matching what
// glReadPixels gives an EGL backend, so the renderer's read-back code serves both.
//
// libOSMesa is not linked: the first OSMesa context loads it (osmesa_library.hpp), and every
// OSMesa and GL call below goes through the entry points resolved there.

#include "twomr/render/offscreen_context.hpp"

#include <algorithm>
#include <string>

#include "gl_functions.hpp"
#include "osmesa_library.hpp"
#include "twomr/render/errors.hpp"

namespace twomr::render {
namespace {

using detail::OsmesaFunctions;
using detail::OsmesaLibrary;

std::string GlErrorName(GLenum code) {
  switch (code) {
    case GL_INVALID_ENUM:
      return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE:
      return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION:
      return "GL_INVALID_OPERATION";
    case GL_STACK_OVERFLOW:
      return "GL_STACK_OVERFLOW";
    case GL_STACK_UNDERFLOW:
      return "GL_STACK_UNDERFLOW";
    case GL_OUT_OF_MEMORY:
      return "GL_OUT_OF_MEMORY";
    default:
      return "GL error " + std::to_string(code);
  }
}

// The one owner of an OSMesaContext. Keeps its own copy of the entry points: a context cached
// by a thread that ends after the library's owner is destroyed still reaches the code, which
// stays mapped (RTLD_NODELETE).
class OsmesaHandle {
 public:
  explicit OsmesaHandle(const OsmesaFunctions& osmesa) : osmesa_(osmesa) {
    // No depth or stencil buffer: the picture is 2-D and drawn in painter's order, and each
    // would cost 4 bytes per pixel per thread.
    context_ = osmesa_.OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, nullptr);
    if (context_ == nullptr) throw BackendError("osmesa", "OSMesaCreateContextExt failed");
  }
  ~OsmesaHandle() {
    // Unbind first so the thread's GL dispatch never points at a destroyed context.
    if (osmesa_.OSMesaGetCurrentContext() == context_) {
      osmesa_.OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
    }
    osmesa_.OSMesaDestroyContext(context_);
  }
  OsmesaHandle(const OsmesaHandle&) = delete;
  OsmesaHandle& operator=(const OsmesaHandle&) = delete;
  OSMesaContext get() const { return context_; }

 private:
  OsmesaFunctions osmesa_;
  OSMesaContext context_ = nullptr;
};

class OsmesaContext final : public OffscreenContext {
 public:
  // `library` is the loaded libOSMesa; the context copies the entry points it needs.
  OsmesaContext(const OsmesaLibrary& library, int width_px, int height_px)
      : osmesa_(library.osmesa()), gl_(library.gl()), context_(osmesa_) {
    GLint max_width = 0, max_height = 0;
    // OSMesaGetIntegerv needs a current context; bind a tiny buffer first.
    bind(1, 1);
    osmesa_.OSMesaGetIntegerv(OSMESA_MAX_WIDTH, &max_width);
    osmesa_.OSMesaGetIntegerv(OSMESA_MAX_HEIGHT, &max_height);
    max_size_px_ = std::min(max_width, max_height);
    GLint max_viewport[2] = {0, 0};
    gl_.glGetIntegerv(GL_MAX_VIEWPORT_DIMS, max_viewport);
    if (max_viewport[0] > 0) max_size_px_ = std::min<int>(max_size_px_, max_viewport[0]);
    if (max_viewport[1] > 0) max_size_px_ = std::min<int>(max_size_px_, max_viewport[1]);
    if (const auto* name = gl_.glGetString(GL_RENDERER)) {
      renderer_name_ = reinterpret_cast<const char*>(name);
    }
    bind(width_px, height_px);
  }

  void bind(int width_px, int height_px) override {
    if (width_px <= 0 || height_px <= 0 ||
        (max_size_px_ > 0 && (width_px > max_size_px_ || height_px > max_size_px_))) {
      throw BackendError("osmesa", "buffer size " + std::to_string(width_px) + "x" +
                                       std::to_string(height_px) + " not supported");
    }
    const auto bytes = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px) * 4;
    if (buffer_.size() == bytes && width_px == width_px_ &&
        osmesa_.OSMesaGetCurrentContext() == context_.get()) {
      // Already current on this buffer: OSMesaMakeCurrent would revalidate the framebuffer
      // (a measurable part of a picture's time) for nothing.
      while (gl_.glGetError() != GL_NO_ERROR) {
      }
      return;
    }
    if (buffer_.size() != bytes) buffer_.assign(bytes, 0);
    if (!osmesa_.OSMesaMakeCurrent(context_.get(), buffer_.data(), GL_UNSIGNED_BYTE, width_px,
                                   height_px)) {
      throw BackendError("osmesa", "OSMesaMakeCurrent failed");
    }
    width_px_ = width_px;
    height_px_ = height_px;
    while (gl_.glGetError() != GL_NO_ERROR) {
    }  // errors of an earlier, failed render must not be blamed on this one
  }

  RgbaView finish_and_read() override {
    gl_.glFinish();
    if (const GLenum error = gl_.glGetError(); error != GL_NO_ERROR) {
      throw BackendError("opengl", "OpenGL reported " + GlErrorName(error));
    }
    return RgbaView{buffer_.data(), width_px_, height_px_, static_cast<std::size_t>(width_px_) * 4};
  }

  int width_px() const override { return width_px_; }
  int height_px() const override { return height_px_; }
  OffscreenBackend backend() const override { return OffscreenBackend::osmesa; }
  std::string_view renderer_name() const override { return renderer_name_; }
  int max_size_px() const override { return max_size_px_; }
  const detail::GlFunctions& gl() const override { return gl_; }

 private:
  OsmesaFunctions osmesa_;
  detail::GlFunctions gl_;
  // Declared before context_ so that the buffer outlives the context that draws into it.
  std::vector<std::uint8_t> buffer_;  // the colour buffer OSMesa draws into, RGBA, bottom-up
  OsmesaHandle context_;
  int width_px_ = 0;
  int height_px_ = 0;
  int max_size_px_ = 0;
  std::string renderer_name_ = "OSMesa";
};

}  // namespace

std::vector<OffscreenBackend> available_backends() { return {OffscreenBackend::osmesa}; }

std::string_view backend_name(OffscreenBackend backend) {
  switch (backend) {
    case OffscreenBackend::automatic:
      return "automatic";
    case OffscreenBackend::osmesa:
      return "osmesa";
    case OffscreenBackend::egl_surfaceless:
      return "egl-surfaceless";
  }
  return "unknown";
}

std::unique_ptr<OffscreenContext> make_offscreen_context(int width_px, int height_px,
                                                         OffscreenBackend backend) {
  switch (backend) {
    case OffscreenBackend::automatic:
    case OffscreenBackend::osmesa:
      // The first context of the process loads libOSMesa.
      return std::make_unique<OsmesaContext>(detail::OsmesaLibrary::instance(), width_px,
                                             height_px);
    case OffscreenBackend::egl_surfaceless:
      break;
  }
  throw BackendError("backend", "off-screen backend '" + std::string(backend_name(backend)) +
                                    "' is not built into twomr_render");
}

}  // namespace twomr::render
