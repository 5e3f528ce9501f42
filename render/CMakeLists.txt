# twomr_render: off-screen top-view pictures of trajectories (OpenGL through OSMesa, FreeType
# text, libpng). Depends on no simulation code: its callers turn trajectories into RobotTracks.
set(TWOMR_RENDER_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf" CACHE FILEPATH
    "TrueType font for labels in rendered pictures (Debian: fonts-dejavu-core)")

add_library(twomr_render
  src/font.cpp
  src/mesh.cpp
  src/offscreen_context.cpp
  src/plan.cpp
  src/png.cpp
  src/renderer.cpp)
target_include_directories(twomr_render
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(twomr_render PRIVATE TWOMR_RENDER_DEFAULT_FONT="${TWOMR_RENDER_FONT}")
# libOSMesa also provides the gl* entry points the renderer calls.
target_link_libraries(twomr_render
  PUBLIC Threads::Threads
  PRIVATE PkgConfig::OSMESA PNG::PNG Freetype::Freetype)
if(TWOMR_SANITIZE)
  # Mesa's OSMesa never frees a small per-context record; see renderer.cpp.
  target_compile_definitions(twomr_render PRIVATE TWOMR_RENDER_LSAN_SUPPRESSIONS=1)
endif()
