#pragma once
// One RAII owner per kind of HDF5 handle (file, group, dataset, dataspace, datatype, attribute,
// property list), and the translation of a failed call into an exception where it happens.
//
// The library's own error printing is switched off (Hdf5Library): a failure becomes one
// Hdf5Error whose message names the call, the object it was about and the library's innermost
// reason ("unable to open file", ...), instead of a stack dump on stderr.
#include <hdf5.h>

#include <string>
#include <utility>

#include "hdf5_error.hpp"

namespace twomr::cli {

// "H5Fcreate 'out.h5': unable to truncate a file which is already open": the call, what it
// was about, and the description of the deepest entry of the library's error stack.
inline std::string hdf5_failure(const std::string& call, const std::string& what) {
  std::string reason;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD,
           [](unsigned, const H5E_error2_t* error, void* data) -> herr_t {
             auto& out = *static_cast<std::string*>(data);
             if (out.empty() && error->desc != nullptr) out = error->desc;
             return 0;
           },
           &reason);
  H5Eclear2(H5E_DEFAULT);
  std::string message = call + " '" + what + "'";
  if (!reason.empty()) message += ": " + reason;
  return message;
}

// Initialises the library once per process and turns off its printing of error stacks, which
// this program reports itself.
class Hdf5Library {
 public:
  Hdf5Library() {
    if (H5open() < 0) throw Hdf5Error("cannot initialise the HDF5 library");
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
};

template <herr_t (*Close)(hid_t)>
class Hdf5Handle {
 public:
  Hdf5Handle() = default;
  // Takes `id` from the call named `call`: a negative id is that call's failure.
  Hdf5Handle(hid_t id, const std::string& call, const std::string& what) : id_(id) {
    if (id_ < 0) throw Hdf5Error(hdf5_failure(call, what));
  }
  ~Hdf5Handle() { reset(); }
  Hdf5Handle(const Hdf5Handle&) = delete;
  Hdf5Handle& operator=(const Hdf5Handle&) = delete;
  Hdf5Handle(Hdf5Handle&& other) noexcept : id_(std::exchange(other.id_, H5I_INVALID_HID)) {}
  Hdf5Handle& operator=(Hdf5Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
    }
    return *this;
  }

  hid_t get() const { return id_; }

  // Closes now and reports a failure (a file's close is where its last writes happen); the
  // destructor closes too but cannot report.
  void close(const std::string& call, const std::string& what) {
    if (id_ < 0) return;
    const herr_t status = Close(std::exchange(id_, H5I_INVALID_HID));
    if (status < 0) throw Hdf5Error(hdf5_failure(call, what));
  }

 private:
  void reset() {
    if (id_ >= 0) Close(std::exchange(id_, H5I_INVALID_HID));
  }

  hid_t id_ = H5I_INVALID_HID;
};

using Hdf5File = Hdf5Handle<H5Fclose>;
using Hdf5Group = Hdf5Handle<H5Gclose>;
using Hdf5Dataset = Hdf5Handle<H5Dclose>;
using Hdf5Dataspace = Hdf5Handle<H5Sclose>;
using Hdf5Datatype = Hdf5Handle<H5Tclose>;
using Hdf5Attribute = Hdf5Handle<H5Aclose>;
using Hdf5PropertyList = Hdf5Handle<H5Pclose>;

// A status-returning call (H5Dwrite, H5Pset_*, ...): a negative status is its failure.
inline void check_hdf5(herr_t status, const std::string& call, const std::string& what) {
  if (status < 0) throw Hdf5Error(hdf5_failure(call, what));
}

}  // namespace twomr::cli
