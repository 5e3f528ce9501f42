#pragma once
// The OpenGL entry points the renderer calls, as pointers a backend fills in.
//
// twomr_render does not link any GL library: libOSMesa links libLLVM, whose static initialisers
// would run at the start of every program that links the renderer, even one that never draws.
// So a backend loads its library when the first context is made and resolves these pointers
// there (OSMesa: dlsym in libOSMesa; an EGL backend would use eglGetProcAddress). GL/gl.h is
// included for the prototypes only: the pointer types come from them, so a mismatch with the
// real signatures is a compile error, not a crash. Nothing here may be called as a plain
// function (glViewport(...)): with no GL library linked, that would fail to link.

#include <GL/gl.h>

namespace twomr::render::detail {

// X(name) for every GL 1.1 function the renderer calls; one list so that the table, its loader
// and the names in its error messages cannot drift apart.
#define TWOMR_RENDER_GL_FUNCTIONS(X) \
  X(glBlendFunc)                     \
  X(glClear)                         \
  X(glClearColor)                    \
  X(glColorPointer)                  \
  X(glDisable)                       \
  X(glDisableClientState)            \
  X(glDrawArrays)                    \
  X(glEnable)                        \
  X(glEnableClientState)             \
  X(glFinish)                        \
  X(glGetError)                      \
  X(glGetIntegerv)                   \
  X(glGetString)                     \
  X(glLoadIdentity)                  \
  X(glMatrixMode)                    \
  X(glOrtho)                         \
  X(glScissor)                       \
  X(glShadeModel)                    \
  X(glVertexPointer)                 \
  X(glViewport)

struct GlFunctions {
#define TWOMR_RENDER_GL_POINTER(name) decltype(&::name) name = nullptr;
  TWOMR_RENDER_GL_FUNCTIONS(TWOMR_RENDER_GL_POINTER)
#undef TWOMR_RENDER_GL_POINTER
};

}  // namespace twomr::render::detail
