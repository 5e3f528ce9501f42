# twomr-sim: runs scenario files without the server. A program on top of the layers: the scenario
# library, protocol's result shapes, and for --png the renderer through twomr_scene.
add_executable(twomr-sim twomr_sim_main.cpp hdf5_loader.cpp bondgraph_command.cpp replay.cpp result_output.cpp)
target_link_libraries(twomr-sim PRIVATE twomr_scenario twomr_protocol twomr_scene ${CMAKE_DL_LIBS})
target_compile_definitions(twomr-sim PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")

# --out RESULT.h5: the HDF5 writer (C API, serial) as a module next to twomr-sim, loaded on the
# first HDF5 result (hdf5_result.hpp says why). It takes the few functions it uses from the
# scenario library (the control modes' names), so the libraries are position-independent, as the
# Python module makes them too.
add_library(twomr_sim_hdf5 MODULE hdf5_module.cpp hdf5_result.cpp)
set_property(TARGET twomr_ode twomr_bondgraph twomr_robot twomr_scenario PROPERTY POSITION_INDEPENDENT_CODE ON)
target_link_libraries(twomr_sim_hdf5 PRIVATE twomr_scenario HDF5::HDF5)
set_target_properties(twomr_sim_hdf5 PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden)
add_dependencies(twomr-sim twomr_sim_hdf5)
