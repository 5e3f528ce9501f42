# twomr-sim: runs scenario files without the server. A program on top of the layers: the scenario
# library, protocol's result shapes, and for --png the renderer through twomr_scene; HDF5 (C API,
# serial) for --out RESULT.h5.
add_executable(twomr-sim twomr_sim_main.cpp hdf5_result.cpp)
target_link_libraries(twomr-sim PRIVATE twomr_scenario twomr_protocol twomr_scene HDF5::HDF5)
target_compile_definitions(twomr-sim PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")
