#pragma once
// A scenario result as an HDF5 file (docs/protocol.md, "Result files: HDF5"): the numbers of
// twomr-sim's JSON result, bit for bit, in columnar datasets with their units as attributes.
//
//   /                     attributes name, t (s), sample_dt (s), duration (s), program, version, layout
//   /ids                  the robot ids, in the scenario's order
//   /trajectories/        t (n); x, y, theta, vx, vy, omega, odometry_* (robots x n), [layout columns,
//                         wheel_speed (robots x n x 3), rows in /ids order              the default]
//   /robots/<id>/         t, x, y, theta, vx, vy, omega, odometry_* (n), wheel_speed  [layout robots]
//                         (n x 3)
//   /final/               the final states, one row per robot in /ids order: t, pose, velocity,
//                         wheel_speed, current, slip (robots x 3), energy/{stored,supplied,dissipated}
//
// The writer is built into a module of its own, libtwomr_sim_hdf5.so (hdf5_module.cpp), which
// twomr-sim loads on the first HDF5 result (hdf5_loader.cpp): linked, libhdf5 and the libraries it
// needs (curl, TLS, ...) would be relocated at every start of the program, which is most of the
// start-up time of a short run (docs/performance.md, "Start-up"). The helpers below need no HDF5.
#include <optional>
#include <string>
#include <vector>

#include "hdf5_error.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::cli {

// True for the names --out writes as HDF5 (".h5" or ".hdf5" at the end).
inline bool is_hdf5_path(const std::string& path) {
  auto ends_with = [&path](const std::string& suffix) {
    return path.size() > suffix.size() && path.compare(path.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  return ends_with(".h5") || ends_with(".hdf5");
}

// Why `id` cannot name an HDF5 group (a '/' in it, or "."), or nothing if it can.
inline std::optional<std::string> hdf5_unfit_id(const std::string& id) {
  if (id.find('/') != std::string::npos) return "an HDF5 group name cannot contain '/'";
  if (id == ".") return "'.' cannot name an HDF5 group";
  return std::nullopt;
}

// columns (the default): one dataset per quantity for all robots, a row per robot, a few objects
// whatever the robot count; robots: a group per robot (a group and eleven datasets per robot, each
// dataset with a units attribute), which costs a fifth of a 10,000-robot run to write
// (docs/performance.md, "Large results: HDF5 against JSON").
enum class Hdf5Layout { robots, columns };

// "robots" / "columns" -> the layout; nothing for another name.
inline std::optional<Hdf5Layout> hdf5_layout_named(const std::string& name) {
  if (name == "robots") return Hdf5Layout::robots;
  if (name == "columns") return Hdf5Layout::columns;
  return std::nullopt;
}

inline const char* to_string(Hdf5Layout layout) { return layout == Hdf5Layout::columns ? "columns" : "robots"; }

struct Hdf5ResultInfo {
  Hdf5Layout layout = Hdf5Layout::columns;
  double sample_dt_s = 0;
  double duration_s = 0;
  std::string program;  // "twomr-sim"
  std::string version;  // the project's version
};

// Writes `result` to `path`, replacing any file there. Throws Hdf5Error naming the call and the
// object that failed; a half-written file is removed. In the module (and in bench_result_files).
void write_hdf5_result(const std::string& path, const sim::ScenarioResult& result,
                       const Hdf5ResultInfo& info);

// Loads the module next to the running program (once; later calls do nothing), so that a missing
// one is reported before a run. Throws Hdf5Error. In twomr-sim, as is the next function.
void load_hdf5_writer();

// write_hdf5_result through the module, loaded on the first call if load_hdf5_writer was not.
void write_hdf5_result_with_module(const std::string& path, const sim::ScenarioResult& result,
                                   const Hdf5ResultInfo& info);

}  // namespace twomr::cli
