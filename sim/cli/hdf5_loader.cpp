// Loads libtwomr_sim_hdf5.so from the running program's directory on the first HDF5 result (see
// hdf5_result.hpp for why the writer is not linked).
#include <dlfcn.h>
#include <unistd.h>

#include <array>
#include <cstddef>
#include <memory>
#include <string>

#include "hdf5_result.hpp"

namespace twomr::cli {
namespace {

using WriteFunction = int (*)(const char*, const sim::ScenarioResult*, const Hdf5ResultInfo*, char*, std::size_t);

constexpr const char* kModuleName = "libtwomr_sim_hdf5.so";

std::string program_directory() {
  std::array<char, 4096> buffer{};
  const ssize_t length = readlink("/proc/self/exe", buffer.data(), buffer.size() - 1);
  if (length <= 0) return ".";
  const std::string path(buffer.data(), static_cast<std::size_t>(length));
  const std::size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

struct Dlclose {
  void operator()(void* handle) const { dlclose(handle); }
};

// The one owner of the module's handle, for the life of the process.
class Module {
 public:
  Module() {
    const std::string file = program_directory() + "/" + kModuleName;
    handle_.reset(dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL));
    if (!handle_) {
      const char* reason = dlerror();
      throw Hdf5Error("cannot load the HDF5 writer " + file + ": " + (reason != nullptr ? reason : "dlopen failed"));
    }
    // dlsym returns void*; POSIX guarantees it converts to a function pointer.
    write_ = reinterpret_cast<WriteFunction>(dlsym(handle_.get(), "twomr_sim_write_hdf5"));
    if (write_ == nullptr) throw Hdf5Error(file + " has no twomr_sim_write_hdf5");
  }
  WriteFunction write() const { return write_; }

 private:
  std::unique_ptr<void, Dlclose> handle_;
  WriteFunction write_ = nullptr;
};

const Module& module() {
  static const Module loaded;
  return loaded;
}

}  // namespace

void load_hdf5_writer() { module(); }

void write_hdf5_result_with_module(const std::string& path, const sim::ScenarioResult& result,
                                   const Hdf5ResultInfo& info) {
  std::array<char, 1024> error{};
  if (module().write()(path.c_str(), &result, &info, error.data(), error.size()) != 0) throw Hdf5Error(error.data());
}

}  // namespace twomr::cli
