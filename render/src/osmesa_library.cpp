#include "osmesa_library.hpp"

#include <dlfcn.h>

#include <string>
#include <type_traits>

#include "twomr/render/errors.hpp"

namespace twomr::render::detail {
namespace {

// dlsym returns void*; POSIX guarantees it converts to a function pointer.
template <typename Function>
void Resolve(void* handle, const char* file_name, const char* name, Function& out) {
  out = reinterpret_cast<Function>(dlsym(handle, name));
  if (out == nullptr) {
    throw BackendError("osmesa", std::string(file_name) + " has no " + name +
                                     ": it is not an OSMesa library");
  }
}

}  // namespace

OsmesaLibrary::OsmesaLibrary(const char* file_name) {
  // RTLD_NODELETE: the handle is closed by its owner, but the code stays mapped until the
  // process ends, because Mesa and LLVM register exit handlers and thread-exit destructors
  // (other threads' contexts) that must still find it after the owner is gone.
  handle_.reset(dlopen(file_name, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE));
  if (handle_ == nullptr) {
    const char* reason = dlerror();
    throw BackendError("osmesa", std::string("cannot load ") + file_name +
                                     ", Mesa's off-screen renderer, needed to draw pictures "
                                     "(Debian: apt-get install libosmesa6): " +
                                     (reason != nullptr ? reason : "unknown dlopen error"));
  }
#define TWOMR_RENDER_RESOLVE_OSMESA(name) Resolve(handle_.get(), file_name, #name, osmesa_.name);
  TWOMR_RENDER_OSMESA_FUNCTIONS(TWOMR_RENDER_RESOLVE_OSMESA)
#undef TWOMR_RENDER_RESOLVE_OSMESA
  // libOSMesa exports the GL API itself (what the linker bound to when the renderer linked it);
  // OSMesaGetProcAddress is asked only for what a build of Mesa might not export.
  const auto resolve_gl = [&](const char* name, auto& out) {
    using Function = std::remove_reference_t<decltype(out)>;
    out = reinterpret_cast<Function>(dlsym(handle_.get(), name));
    if (out == nullptr) out = reinterpret_cast<Function>(osmesa_.OSMesaGetProcAddress(name));
    if (out == nullptr) {
      throw BackendError("osmesa", std::string(file_name) + " provides no " + name);
    }
  };
#define TWOMR_RENDER_RESOLVE_GL(name) resolve_gl(#name, gl_.name);
  TWOMR_RENDER_GL_FUNCTIONS(TWOMR_RENDER_RESOLVE_GL)
#undef TWOMR_RENDER_RESOLVE_GL
}

void OsmesaLibrary::Dlclose::operator()(void* handle) const { dlclose(handle); }

const OsmesaLibrary& OsmesaLibrary::instance() {
  // A function-local static is initialised once even when threads race to it, and an
  // initialisation that throws leaves it uninitialised for the next caller to try.
  static const OsmesaLibrary library(kOsmesaLibraryName);
  return library;
}

}  // namespace twomr::render::detail
