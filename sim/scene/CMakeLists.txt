# twomr_scene: simulations as the renderer's tracks (header only). The one place where the
# simulation layers meet render; its users are the programs that draw (server, twomr-sim, Python).
add_library(twomr_scene INTERFACE)
target_include_directories(twomr_scene INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(twomr_scene INTERFACE twomr_scenario twomr_render)
