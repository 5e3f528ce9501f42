# twomr_render: off-screen top-view pictures of trajectories (OpenGL through OSMesa, FreeType
# text, libpng). Depends on no simulation code: its callers turn trajectories into RobotTracks.
set(TWOMR_RENDER_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf" CACHE FILEPATH
    "TrueType font for labels in rendered pictures (Debian: fonts-dejavu-core)")

add_library(twomr_render
  src/font.cpp
  src/mesh.cpp
  src/occupancy.cpp
  src/offscreen_context.cpp
  src/osmesa_library.cpp
  src/plan.cpp
  src/png.cpp
  src/renderer.cpp)
target_include_directories(twomr_render
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(twomr_render PRIVATE TWOMR_RENDER_DEFAULT_FONT="${TWOMR_RENDER_FONT}")
# libOSMesa (and the gl* entry points it provides) is not linked but loaded with dlopen by the
# first picture (src/osmesa_library.cpp): linking it would load libLLVM into every program that
# links the renderer. Only its headers are used here, for the prototypes.
target_include_directories(twomr_render SYSTEM PRIVATE
  $<TARGET_PROPERTY:PkgConfig::OSMESA,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_options(twomr_render PRIVATE
  $<TARGET_PROPERTY:PkgConfig::OSMESA,INTERFACE_COMPILE_OPTIONS>)
target_link_libraries(twomr_render
  PUBLIC Threads::Threads
  PRIVATE PNG::PNG Freetype::Freetype ${CMAKE_DL_LIBS})
if(TWOMR_SANITIZE)
  # Mesa's OSMesa never frees a small per-context record; see renderer.cpp.
  target_compile_definitions(twomr_render PRIVATE TWOMR_RENDER_LSAN_SUPPRESSIONS=1)
endif()
