// The HDF5 result writer. The layout is in hdf5_result.hpp and docs/protocol.md ("Result files:
// HDF5"); why it is a group per robot with plain contiguous datasets, and what that costs, is in
// docs/performance.md ("Large results: HDF5 against JSON").
//
// Every number is written as the IEEE double the simulation computed (H5T_IEEE_F64LE, no
// conversion on a little-endian machine), so the file holds the JSON result's numbers bit for bit.
// Objects are created without modification times, so the same run writes the same bytes.
#include "hdf5_result.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <exception>

#include "hdf5_handles.hpp"

namespace twomr::cli {

namespace {

using Shape = std::vector<hsize_t>;

hsize_t elements(const Shape& dims) {
  hsize_t count = 1;
  for (const hsize_t d : dims) count *= d;
  return count;
}

class ResultWriter {
 public:
  explicit ResultWriter(const std::string& path) : path_(path) {
    Hdf5PropertyList fcpl(H5Pcreate(H5P_FILE_CREATE), "H5Pcreate", "file creation");
    check_hdf5(H5Pset_obj_track_times(fcpl.get(), false), "H5Pset_obj_track_times", path);
    file_ = Hdf5File(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), H5P_DEFAULT), "H5Fcreate", path);

    gcpl_ = Hdf5PropertyList(H5Pcreate(H5P_GROUP_CREATE), "H5Pcreate", "group creation");
    check_hdf5(H5Pset_obj_track_times(gcpl_.get(), false), "H5Pset_obj_track_times", "groups");
    // Every element is written right after the dataset is made, so a fill would be wasted work.
    dcpl_ = Hdf5PropertyList(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", "dataset creation");
    check_hdf5(H5Pset_obj_track_times(dcpl_.get(), false), "H5Pset_obj_track_times", "datasets");
    check_hdf5(H5Pset_fill_time(dcpl_.get(), H5D_FILL_TIME_NEVER), "H5Pset_fill_time", "datasets");

    text_dcpl_ = Hdf5PropertyList(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", "dataset creation");
    check_hdf5(H5Pset_obj_track_times(text_dcpl_.get(), false), "H5Pset_obj_track_times", "datasets");
    text_ = Hdf5Datatype(H5Tcopy(H5T_C_S1), "H5Tcopy", "text type");
    check_hdf5(H5Tset_size(text_.get(), H5T_VARIABLE), "H5Tset_size", "text type");
    check_hdf5(H5Tset_cset(text_.get(), H5T_CSET_UTF8), "H5Tset_cset", "text type");
    scalar_ = Hdf5Dataspace(H5Screate(H5S_SCALAR), "H5Screate", "scalar");
  }

  hid_t root() const { return file_.get(); }

  Hdf5Group group(hid_t parent, const std::string& name, const std::string& what) {
    return Hdf5Group(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl_.get(), H5P_DEFAULT), "H5Gcreate2", what);
  }

  void text_attribute(hid_t object, const char* name, const std::string& value, const std::string& what) {
    Hdf5Attribute attribute(H5Acreate2(object, name, text_.get(), scalar_.get(), H5P_DEFAULT, H5P_DEFAULT),
                            "H5Acreate2", what + "@" + name);
    const char* data = value.c_str();
    check_hdf5(H5Awrite(attribute.get(), text_.get(), &data), "H5Awrite", what + "@" + name);
  }

  void number_attribute(hid_t object, const char* name, double value, const std::string& what) {
    Hdf5Attribute attribute(
        H5Acreate2(object, name, H5T_IEEE_F64LE, scalar_.get(), H5P_DEFAULT, H5P_DEFAULT), "H5Acreate2",
        what + "@" + name);
    check_hdf5(H5Awrite(attribute.get(), H5T_NATIVE_DOUBLE, &value), "H5Awrite", what + "@" + name);
  }

  // A dataset of doubles of shape `dims` (row-major), with its units.
  void numbers(hid_t parent, const char* name, const double* data, const Shape& dims, const char* units,
               const std::string& what) {
    const hid_t space = dataspace(dims, what);
    Hdf5Dataset dataset(
        H5Dcreate2(parent, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl_.get(), H5P_DEFAULT), "H5Dcreate2", what);
    if (elements(dims) > 0) {
      check_hdf5(H5Dwrite(dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "H5Dwrite", what);
    }
    text_attribute(dataset.get(), "units", units, what);
  }

  // A dataset of doubles of shape `dims` (row-major), with its units, written a slab of whole
  // rows (first index) at a time: fill(first_row, rows, out) puts rows [first_row, first_row +
  // rows) into `out`. The slab stays in the cache between filling and writing, and a result of
  // many robots needs no buffer the size of a whole dataset (48 MB for 10,000 robots' wheels).
  template <class Fill>
  void numbers_by_rows(hid_t parent, const char* name, const Shape& dims, const char* units, const std::string& what,
                       Fill&& fill) {
    const hid_t space = dataspace(dims, what);
    Hdf5Dataset dataset(
        H5Dcreate2(parent, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl_.get(), H5P_DEFAULT), "H5Dcreate2", what);
    const hsize_t rows = dims.front();
    if (elements(dims) > 0) {
      const hsize_t per_row = elements(dims) / rows;
      const hsize_t slab_rows = std::min(rows, std::max<hsize_t>(1, kSlabDoubles / per_row));
      slab_.resize(slab_rows * per_row);
      Hdf5Dataspace file_space(H5Dget_space(dataset.get()), "H5Dget_space", what);
      Shape start(dims.size(), 0);
      Shape count = dims;
      for (hsize_t first = 0; first < rows; first += slab_rows) {
        start[0] = first;
        count[0] = std::min(slab_rows, rows - first);
        fill(static_cast<std::size_t>(first), static_cast<std::size_t>(count[0]), slab_.data());
        check_hdf5(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr),
                   "H5Sselect_hyperslab", what);
        const hid_t memory = dataspace(count, what);
        check_hdf5(H5Dwrite(dataset.get(), H5T_NATIVE_DOUBLE, memory, file_space.get(), H5P_DEFAULT, slab_.data()),
                   "H5Dwrite", what);
      }
    }
    text_attribute(dataset.get(), "units", units, what);
  }

  void texts(hid_t parent, const char* name, const std::vector<const char*>& values, const std::string& what) {
    const hid_t space = dataspace({values.size()}, what);
    // Variable-length data needs its fill value defined, so not dcpl_ (which never fills).
    Hdf5Dataset dataset(
        H5Dcreate2(parent, name, text_.get(), space, H5P_DEFAULT, text_dcpl_.get(), H5P_DEFAULT), "H5Dcreate2", what);
    if (!values.empty()) {
      check_hdf5(H5Dwrite(dataset.get(), text_.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite", what);
    }
  }

  void integers(hid_t parent, const char* name, const std::vector<std::int64_t>& values, const std::string& what) {
    const hid_t space = dataspace({values.size()}, what);
    Hdf5Dataset dataset(
        H5Dcreate2(parent, name, H5T_STD_I64LE, space, H5P_DEFAULT, dcpl_.get(), H5P_DEFAULT), "H5Dcreate2", what);
    if (!values.empty()) {
      check_hdf5(H5Dwrite(dataset.get(), H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), "H5Dwrite",
                 what);
    }
  }

  // Closing the file flushes its metadata: the last place a full disk shows.
  void finish() {
    scalar_.close("H5Sclose", "scalar");
    text_.close("H5Tclose", "text type");
    for (auto& space : spaces_) space.close("H5Sclose", "dataspace");
    file_.close("H5Fclose", path_);
  }

 private:
  // Dataspaces are kept by shape: every trajectory of a run has the same length, so a run needs
  // a handful whatever its robot count.
  hid_t dataspace(const Shape& dims, const std::string& what) {
    for (std::size_t i = 0; i < shapes_.size(); ++i) {
      if (shapes_[i] == dims) return spaces_[i].get();
    }
    spaces_.emplace_back(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "H5Screate_simple", what);
    shapes_.push_back(dims);
    return spaces_.back().get();
  }

  // 256 KiB of doubles: a slab that stays in the cache.
  static constexpr hsize_t kSlabDoubles = 32768;

  std::string path_;
  std::vector<double> slab_;
  Hdf5File file_;
  Hdf5PropertyList gcpl_, dcpl_, text_dcpl_;
  Hdf5Datatype text_;
  Hdf5Dataspace scalar_;
  std::vector<Shape> shapes_;
  std::vector<Hdf5Dataspace> spaces_;
};

// Every column of a trajectory has one value per sample time: what the writers below rely on.
void check_columns(const sim::Trajectory& trajectory) {
  const std::size_t n = trajectory.size();
  for (const auto* column : {&trajectory.x_m, &trajectory.y_m, &trajectory.theta_rad, &trajectory.vx_m_s,
                             &trajectory.vy_m_s, &trajectory.omega_rad_s, &trajectory.wheel_speed_rad_s[0],
                             &trajectory.wheel_speed_rad_s[1], &trajectory.wheel_speed_rad_s[2],
                             &trajectory.odometry_x_m, &trajectory.odometry_y_m, &trajectory.odometry_theta_rad}) {
    if (column->size() != n) {
      throw Hdf5Error("robot '" + trajectory.id + "': a trajectory column has " + std::to_string(column->size()) +
                      " samples, not " + std::to_string(n));
    }
  }
}

// Three columns of one length as rows of three, into `out`.
void interleave(const std::array<std::vector<double>, 3>& columns, std::vector<double>& out) {
  const std::size_t n = columns[0].size();
  out.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < 3; ++k) out[3 * i + k] = columns[k][i];
  }
}

void write_trajectory(ResultWriter& w, hid_t robots, const sim::Trajectory& trajectory, std::vector<double>& rows) {
  check_columns(trajectory);
  const std::string what = "/robots/" + trajectory.id;
  Hdf5Group group = w.group(robots, trajectory.id, what);
  const std::size_t n = trajectory.size();
  const struct {
    const char* name;
    const std::vector<double>& values;
    const char* units;
  } columns[] = {{"t", trajectory.t_s, "s"},          {"x", trajectory.x_m, "m"},
                 {"y", trajectory.y_m, "m"},          {"theta", trajectory.theta_rad, "rad"},
                 {"vx", trajectory.vx_m_s, "m/s"},    {"vy", trajectory.vy_m_s, "m/s"},
                 {"omega", trajectory.omega_rad_s, "rad/s"}, {"odometry_x", trajectory.odometry_x_m, "m"},
                 {"odometry_y", trajectory.odometry_y_m, "m"}, {"odometry_theta", trajectory.odometry_theta_rad, "rad"}};
  for (const auto& column : columns) {
    w.numbers(group.get(), column.name, column.values.data(), {n}, column.units, what + "/" + column.name);
  }
  interleave(trajectory.wheel_speed_rad_s, rows);
  w.numbers(group.get(), "wheel_speed", rows.data(), {n, 3}, "rad/s", what + "/wheel_speed");
  group.close("H5Gclose", what);
}

// Layout columns: every robot's samples of one quantity in one dataset, a row per robot. The
// sample times are the simulation's (k * sample_dt for every robot), so they are written once.
void write_columns(ResultWriter& w, const std::vector<sim::Trajectory>& trajectories) {
  Hdf5Group group = w.group(w.root(), "trajectories", "/trajectories");
  const std::size_t robots = trajectories.size();
  const std::size_t n = robots > 0 ? trajectories.front().size() : 0;
  for (const sim::Trajectory& trajectory : trajectories) {
    check_columns(trajectory);
    if (trajectory.t_s != trajectories.front().t_s) {
      throw Hdf5Error("robot '" + trajectory.id + "' has other sample times than robot '" +
                      trajectories.front().id + "': write it with --h5-layout robots");
    }
  }
  w.numbers(group.get(), "t", robots > 0 ? trajectories.front().t_s.data() : nullptr, {n}, "s", "/trajectories/t");

  const struct {
    const char* name;
    std::vector<double> sim::Trajectory::*values;
    const char* units;
  } columns[] = {{"x", &sim::Trajectory::x_m, "m"},           {"y", &sim::Trajectory::y_m, "m"},
                 {"theta", &sim::Trajectory::theta_rad, "rad"}, {"vx", &sim::Trajectory::vx_m_s, "m/s"},
                 {"vy", &sim::Trajectory::vy_m_s, "m/s"},     {"omega", &sim::Trajectory::omega_rad_s, "rad/s"},
                 {"odometry_x", &sim::Trajectory::odometry_x_m, "m"},
                 {"odometry_y", &sim::Trajectory::odometry_y_m, "m"},
                 {"odometry_theta", &sim::Trajectory::odometry_theta_rad, "rad"}};
  for (const auto& column : columns) {
    w.numbers_by_rows(group.get(), column.name, {robots, n}, column.units, std::string("/trajectories/") + column.name,
                      [&](std::size_t first, std::size_t rows, double* out) {
                        for (std::size_t r = first; r < first + rows; ++r) {
                          const std::vector<double>& values = trajectories[r].*column.values;
                          out = std::copy(values.begin(), values.end(), out);
                        }
                      });
  }
  w.numbers_by_rows(group.get(), "wheel_speed", {robots, n, 3}, "rad/s", "/trajectories/wheel_speed",
                    [&](std::size_t first, std::size_t rows, double* out) {
                      for (std::size_t r = first; r < first + rows; ++r) {
                        const auto& wheels = trajectories[r].wheel_speed_rad_s;
                        for (std::size_t i = 0; i < n; ++i) {
                          for (std::size_t k = 0; k < 3; ++k) *out++ = wheels[k][i];
                        }
                      }
                    });
  group.close("H5Gclose", "/trajectories");
}

void write_final_states(ResultWriter& w, const std::vector<sim::RobotState>& states) {
  Hdf5Group final_group = w.group(w.root(), "final", "/final");
  const std::size_t n = states.size();
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = states[i].t_s;
  w.numbers(final_group.get(), "t", t.data(), {n}, "s", "/final/t");

  std::vector<double> rows(3 * n);
  auto triples = [&](const char* name, const char* units, auto member) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto& value = member(states[i].obs);
      for (std::size_t k = 0; k < 3; ++k) rows[3 * i + k] = value[k];
    }
    w.numbers(final_group.get(), name, rows.data(), {n, 3}, units, std::string("/final/") + name);
  };
  triples("pose", "[m, m, rad]", [](const sim::RobotObservation& o) -> const auto& { return o.pose; });
  triples("velocity", "[m/s, m/s, rad/s]", [](const sim::RobotObservation& o) -> const auto& { return o.velocity; });
  triples("wheel_speed", "rad/s", [](const sim::RobotObservation& o) -> const auto& { return o.wheel_speed_rad_s; });
  triples("current", "A", [](const sim::RobotObservation& o) -> const auto& { return o.current_A; });
  triples("slip", "m/s", [](const sim::RobotObservation& o) -> const auto& { return o.slip_m_s; });
  auto control_triples = [&](const char* name, const char* units, auto member) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto& value = member(states[i].control);
      for (std::size_t k = 0; k < 3; ++k) rows[3 * i + k] = value[k];
    }
    w.numbers(final_group.get(), name, rows.data(), {n, 3}, units, std::string("/final/") + name);
  };
  control_triples("odometry", "[m, m, rad]", [](const sim::ControlObservation& c) -> const auto& { return c.odometry; });
  control_triples("target", "rad/s", [](const sim::ControlObservation& c) -> const auto& { return c.target_rad_s; });
  std::vector<const char*> modes;
  std::vector<std::int64_t> saturated;
  for (const auto& state : states) {
    modes.push_back(sim::to_string(state.control.mode));
    saturated.push_back(state.control.saturated ? 1 : 0);
  }
  w.texts(final_group.get(), "control", modes, "/final/control");
  w.integers(final_group.get(), "saturated", saturated, "/final/saturated");

  Hdf5Group energy = w.group(final_group.get(), "energy", "/final/energy");
  auto energies = [&](const char* name, auto member) {
    for (std::size_t i = 0; i < n; ++i) t[i] = member(states[i].obs.energy);
    w.numbers(energy.get(), name, t.data(), {n}, "J", std::string("/final/energy/") + name);
  };
  energies("stored", [](const sim::EnergyState& e) { return e.stored_J; });
  energies("supplied", [](const sim::EnergyState& e) { return e.supplied_J; });
  energies("dissipated", [](const sim::EnergyState& e) { return e.dissipated_J; });
  energy.close("H5Gclose", "/final/energy");
  final_group.close("H5Gclose", "/final");
}

// The run's events in order, a row each: t, robot, event, index (-1 when the event has none)
// and with ("" when it names no other robot; robot ids are never empty).
void write_events(ResultWriter& w, const std::vector<sim::SimEvent>& events) {
  Hdf5Group group = w.group(w.root(), "events", "/events");
  std::vector<double> t;
  std::vector<const char*> robots, kinds, others;
  std::vector<std::int64_t> indices;
  for (const auto& event : events) {
    t.push_back(event.t_s);
    robots.push_back(event.robot.c_str());
    kinds.push_back(event.event.c_str());
    indices.push_back(event.index.value_or(-1));
    others.push_back(event.with ? event.with->c_str() : "");
  }
  w.numbers(group.get(), "t", t.data(), {t.size()}, "s", "/events/t");
  w.texts(group.get(), "robot", robots, "/events/robot");
  w.texts(group.get(), "event", kinds, "/events/event");
  w.integers(group.get(), "index", indices, "/events/index");
  w.texts(group.get(), "with", others, "/events/with");
  group.close("H5Gclose", "/events");
}

void write_all(const std::string& path, const sim::ScenarioResult& result, const Hdf5ResultInfo& info,
               bool& created) {
  ResultWriter w(path);
  created = true;
  w.text_attribute(w.root(), "name", result.name, "/");
  w.number_attribute(w.root(), "t", result.t_s, "/");
  w.number_attribute(w.root(), "sample_dt", info.sample_dt_s, "/");
  w.number_attribute(w.root(), "duration", info.duration_s, "/");
  w.text_attribute(w.root(), "program", info.program, "/");
  w.text_attribute(w.root(), "version", info.version, "/");
  w.text_attribute(w.root(), "layout", to_string(info.layout), "/");

  std::vector<const char*> ids;
  ids.reserve(result.final_states.size());
  for (const auto& state : result.final_states) ids.push_back(state.id.c_str());
  w.texts(w.root(), "ids", ids, "/ids");

  if (info.layout == Hdf5Layout::columns) {
    write_columns(w, result.trajectories);
  } else {
    Hdf5Group robots = w.group(w.root(), "robots", "/robots");
    std::vector<double> rows;
    for (const auto& trajectory : result.trajectories) write_trajectory(w, robots.get(), trajectory, rows);
    robots.close("H5Gclose", "/robots");
  }

  write_final_states(w, result.final_states);
  write_events(w, result.events);
  w.finish();
}

}  // namespace

void write_hdf5_result(const std::string& path, const sim::ScenarioResult& result, const Hdf5ResultInfo& info) {
  static const Hdf5Library library;
  bool created = false;
  try {
    write_all(path, result, info, created);
  } catch (...) {
    // Every handle is closed by now (the writer is gone): what was written is no result. A file
    // that could not even be created is left as it was.
    if (created) std::remove(path.c_str());
    throw;
  }
}

}  // namespace twomr::cli
