# twomr-sim: runs scenario files without the server. A program on top of the layers: it links the
# scenario library, and the renderer for --png (sim_tracks.hpp turns trajectories into tracks).
add_executable(twomr-sim twomr_sim_main.cpp)
target_link_libraries(twomr-sim PRIVATE twomr_scenario twomr_protocol twomr_render)
