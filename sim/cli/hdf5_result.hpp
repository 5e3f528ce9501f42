#pragma once
// A scenario result as an HDF5 file (docs/protocol.md, "Result files: HDF5"): the numbers of
// twomr-sim's JSON result, bit for bit, in columnar datasets with their units as attributes.
//
//   /                     attributes name, t (s), sample_dt (s), duration (s), program, version, layout
//   /ids                  the robot ids, in the scenario's order
//   /robots/<id>/         t, x, y, theta, vx, vy, omega (n), wheel_speed (n x 3)      [layout robots]
//   /trajectories/        t (n); x, y, theta, vx, vy, omega (robots x n),             [layout columns]
//                         wheel_speed (robots x n x 3), rows in /ids order
//   /final/               the final states, one row per robot in /ids order: t, pose, velocity,
//                         wheel_speed, current, slip (robots x 3), energy/{stored,supplied,dissipated}
#include <optional>
#include <string>
#include <vector>

#include "twomr/scenario/simulation.hpp"

namespace twomr::cli {

// True for the names --out writes as HDF5 (".h5" or ".hdf5" at the end).
bool is_hdf5_path(const std::string& path);

// Why `id` cannot name an HDF5 group (a '/' in it, or "."), or nothing if it can.
std::optional<std::string> hdf5_unfit_id(const std::string& id);

// robots: a group per robot (eight HDF5 objects per robot, each with a units attribute);
// columns: one dataset per quantity for all robots, a few objects whatever the robot count.
enum class Hdf5Layout { robots, columns };

// "robots" / "columns" -> the layout; nothing for another name.
std::optional<Hdf5Layout> hdf5_layout_named(const std::string& name);
const char* to_string(Hdf5Layout layout);

struct Hdf5ResultInfo {
  Hdf5Layout layout = Hdf5Layout::robots;
  double sample_dt_s = 0;
  double duration_s = 0;
  std::string program;  // "twomr-sim"
  std::string version;  // the project's version
};

// Writes `result` to `path`, replacing any file there. Throws Hdf5Error naming the call and the
// object that failed; a half-written file is removed.
void write_hdf5_result(const std::string& path, const sim::ScenarioResult& result,
                       const Hdf5ResultInfo& info);

}  // namespace twomr::cli
