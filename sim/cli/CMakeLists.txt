# twomr-sim: runs scenario files without the server. A program on top of the layers: the scenario
# library, protocol's result shapes, and for --png the renderer through twomr_scene.
add_executable(twomr-sim twomr_sim_main.cpp bondgraph_command.cpp replay.cpp)
target_link_libraries(twomr-sim PRIVATE twomr_scenario twomr_protocol twomr_scene)
