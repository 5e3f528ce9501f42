# twomr-sim: runs scenario files without the server. A program on top of the layers: the scenario
# library, protocol's result shapes, and for --png the renderer through twomr_scene.
add_executable(twomr-sim twomr_sim_main.cpp hdf5_loader.cpp)
target_link_libraries(twomr-sim PRIVATE twomr_scenario twomr_protocol twomr_scene ${CMAKE_DL_LIBS})
target_compile_definitions(twomr-sim PRIVATE TWOMR_VERSION="${PROJECT_VERSION}")

# --out RESULT.h5: the HDF5 writer (C API, serial) as a module next to twomr-sim, loaded on the
# first HDF5 result (hdf5_result.hpp says why). It uses only the scenario library's headers.
add_library(twomr_sim_hdf5 MODULE hdf5_module.cpp hdf5_result.cpp)
target_include_directories(twomr_sim_hdf5 PRIVATE $<TARGET_PROPERTY:twomr_scenario,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(twomr_sim_hdf5 PRIVATE HDF5::HDF5 nlohmann_json::nlohmann_json)
set_target_properties(twomr_sim_hdf5 PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden)
add_dependencies(twomr-sim twomr_sim_hdf5)
