#pragma once
// libOSMesa, loaded with dlopen when the first OSMesa context is made rather than linked.
//
// Linking it would load libLLVM (which libOSMesa links) into every program that links the
// renderer and run LLVM's static initialisers before main, whether or not a picture is ever
// drawn; loaded here, a program that draws nothing never maps either library.

#include <GL/osmesa.h>

#include <memory>

#include "gl_functions.hpp"

namespace twomr::render::detail {

// Mesa's soname for the OSMesa ABI (Debian: package libosmesa6).
inline constexpr const char* kOsmesaLibraryName = "libOSMesa.so.8";

// X(name) for every OSMesa function the OSMesa backend calls.
#define TWOMR_RENDER_OSMESA_FUNCTIONS(X) \
  X(OSMesaCreateContextExt)              \
  X(OSMesaDestroyContext)                \
  X(OSMesaGetCurrentContext)             \
  X(OSMesaGetIntegerv)                   \
  X(OSMesaGetProcAddress)                \
  X(OSMesaMakeCurrent)

struct OsmesaFunctions {
#define TWOMR_RENDER_OSMESA_POINTER(name) decltype(&::name) name = nullptr;
  TWOMR_RENDER_OSMESA_FUNCTIONS(TWOMR_RENDER_OSMESA_POINTER)
#undef TWOMR_RENDER_OSMESA_POINTER
};

// The one owner of a dlopen handle of an OSMesa library, with every entry point resolved.
class OsmesaLibrary {
 public:
  // Loads `file_name` (found the way dlopen finds a library) and resolves the OSMesa functions
  // and GlFunctions. Throws BackendError (field "osmesa") naming the library and what failed.
  explicit OsmesaLibrary(const char* file_name);

  // The process's libOSMesa (kOsmesaLibraryName), loaded by the first call. Concurrent first
  // calls from several threads load it once and all get the same library. While it cannot be
  // loaded every call throws BackendError and the next call tries again.
  static const OsmesaLibrary& instance();

  const OsmesaFunctions& osmesa() const { return osmesa_; }
  const GlFunctions& gl() const { return gl_; }

 private:
  struct Dlclose {
    void operator()(void* handle) const;
  };
  std::unique_ptr<void, Dlclose> handle_;  // the one owner of the dlopen handle
  OsmesaFunctions osmesa_;
  GlFunctions gl_;
};

}  // namespace twomr::render::detail
