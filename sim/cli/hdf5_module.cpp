// The entry point of libtwomr_sim_hdf5.so, the module that holds the HDF5 writer (see
// hdf5_result.hpp for why it is a module). A C function, so that dlsym finds it by name; errors
// come back as text rather than as an exception thrown across the dlopen boundary.
#include <cstddef>
#include <cstring>
#include <exception>

#include "hdf5_result.hpp"

extern "C" __attribute__((visibility("default"))) int twomr_sim_write_hdf5(
    const char* path, const twomr::sim::ScenarioResult* result, const twomr::cli::Hdf5ResultInfo* info,
    char* error, std::size_t error_size) {
  try {
    twomr::cli::write_hdf5_result(path, *result, *info);
    return 0;
  } catch (const std::exception& e) {
    std::strncpy(error, e.what(), error_size - 1);
    error[error_size - 1] = '\0';
    return 1;
  }
}
