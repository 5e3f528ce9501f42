# Writing large scenario results (docs/performance.md, "Large results: HDF5 against JSON"): JSON,
# twomr-sim's HDF5 writer (compiled from sim/cli, the program it belongs to), other HDF5 layouts, NPY.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_result_files.cpp)
  add_executable(bench_result_files bench_result_files.cpp ${PROJECT_SOURCE_DIR}/sim/cli/hdf5_result.cpp)
  target_include_directories(bench_result_files PRIVATE ${PROJECT_SOURCE_DIR}/sim/cli)
  target_link_libraries(bench_result_files PRIVATE twomr_scenario twomr_protocol HDF5::HDF5 benchmark::benchmark)
endif()
