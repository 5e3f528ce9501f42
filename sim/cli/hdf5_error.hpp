#pragma once
// A result that could not be written as HDF5: the message names the call and the object.
#include <stdexcept>

namespace twomr::cli {

class Hdf5Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace twomr::cli
