// Writing a large scenario result: twomr-sim's JSON against HDF5 layouts and raw NPY files
// (docs/performance.md, "Large results: HDF5 against JSON").
//
// The result is made up, not simulated, so that only the writing is timed: N robots of 201
// samples (2 s at sample_dt 0.01, the run) of the thirteen columns of a trajectory
// (npy and the other per-robot HDF5 layouts write the ten of docs/protocol.md's first version),
// each number a full-precision double (the
// number formatter's cost depends on the digits). Each benchmark writes one file (or one folder)
// under $TMPDIR and times the process CPU and the wall clock of making it; the same result is
// used for every format.
//
//   json              to_json(result).dump() and one write: what twomr-sim --out RESULT.json does
//   Hdf5              the shipped writer (sim/cli/hdf5_result.cpp), layout robots: a group per
//                     robot, contiguous datasets
//   Hdf5Compact       the same layout with compact datasets (data in the object header)
//   Hdf5Chunked       the same layout with one chunk per dataset
//   Hdf5Columns       the shipped writer, layout columns: one dataset per quantity across robots
//   Npy               one .npy file per quantity (robots x samples), written with fwrite
#include <benchmark/benchmark.h>
#include <hdf5.h>

#include <sys/stat.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "hdf5_handles.hpp"
#include "hdf5_result.hpp"
#include "twomr/protocol/shapes.hpp"

namespace {

namespace ts = twomr::sim;
namespace cli = twomr::cli;

constexpr std::size_t kSamples = 201;
constexpr const char* kQuantities[] = {"t",  "x",     "y",             "theta",         "vx",
                                       "vy", "omega", "wheel_speed_0", "wheel_speed_1", "wheel_speed_2"};

std::string scratch(const std::string& name) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir != nullptr ? dir : "/tmp") + "/twomr-bench-" + name;
}

const ts::ScenarioResult& result_of(std::size_t robots) {
  static std::size_t made = 0;
  static ts::ScenarioResult result;
  if (made == robots) return result;
  result = {};
  result.name = "bench";
  result.t_s = 2.0;
  std::uint64_t state = 20261217;
  auto next = [&state] {  // splitmix64 to [0, 1): the same numbers on every run
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  };
  for (std::size_t r = 0; r < robots; ++r) {
    ts::Trajectory trajectory;
    trajectory.id = std::string("r").append(std::to_string(r));
    for (std::size_t k = 0; k < kSamples; ++k) {
      trajectory.t_s.push_back(static_cast<double>(k) * 0.01);
      for (auto* column : {&trajectory.x_m, &trajectory.y_m, &trajectory.theta_rad, &trajectory.vx_m_s,
                           &trajectory.vy_m_s, &trajectory.omega_rad_s, &trajectory.odometry_x_m,
                           &trajectory.odometry_y_m, &trajectory.odometry_theta_rad}) {
        column->push_back(next() * 4 - 2);
      }
      for (auto& column : trajectory.wheel_speed_rad_s) column.push_back(next() * 40 - 20);
    }
    ts::RobotState state_at_end;
    state_at_end.id = trajectory.id;
    state_at_end.t_s = 2.0;
    state_at_end.obs.pose = {trajectory.x_m.back(), trajectory.y_m.back(), trajectory.theta_rad.back()};
    result.final_states.push_back(state_at_end);
    result.trajectories.push_back(std::move(trajectory));
  }
  made = robots;
  return result;
}

void write_json(const ts::ScenarioResult& result, const std::string& path) {
  const std::string text = twomr::protocol::to_json(result).dump() + "\n";
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// The shipped layout with another dataset layout: a group per robot, eight datasets each.
void write_hdf5_layout(const ts::ScenarioResult& result, const std::string& path, H5D_layout_t layout) {
  cli::Hdf5File file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate", path);
  cli::Hdf5PropertyList dcpl(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", "dcpl");
  cli::Hdf5PropertyList dcpl3(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate", "dcpl");
  const hsize_t dims[2] = {kSamples, 3};
  cli::check_hdf5(H5Pset_layout(dcpl.get(), layout), "H5Pset_layout", "dcpl");
  cli::check_hdf5(H5Pset_layout(dcpl3.get(), layout), "H5Pset_layout", "dcpl");
  if (layout == H5D_CHUNKED) {
    cli::check_hdf5(H5Pset_chunk(dcpl.get(), 1, dims), "H5Pset_chunk", "dcpl");
    cli::check_hdf5(H5Pset_chunk(dcpl3.get(), 2, dims), "H5Pset_chunk", "dcpl");
  }
  for (hid_t p : {dcpl.get(), dcpl3.get()}) {
    cli::check_hdf5(H5Pset_obj_track_times(p, false), "H5Pset_obj_track_times", "dcpl");
    cli::check_hdf5(H5Pset_fill_time(p, H5D_FILL_TIME_NEVER), "H5Pset_fill_time", "dcpl");
  }
  cli::Hdf5Dataspace one(H5Screate_simple(1, dims, nullptr), "H5Screate_simple", "n");
  cli::Hdf5Dataspace three(H5Screate_simple(2, dims, nullptr), "H5Screate_simple", "n x 3");
  cli::Hdf5Datatype text(H5Tcopy(H5T_C_S1), "H5Tcopy", "text");
  H5Tset_size(text.get(), H5T_VARIABLE);
  cli::Hdf5Dataspace scalar(H5Screate(H5S_SCALAR), "H5Screate", "scalar");
  cli::Hdf5Group robots(H5Gcreate2(file.get(), "robots", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", "robots");
  std::vector<double> rows(3 * kSamples);
  for (const ts::Trajectory& trajectory : result.trajectories) {
    cli::Hdf5Group group(H5Gcreate2(robots.get(), trajectory.id.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                         "H5Gcreate2", trajectory.id);
    auto put = [&](const char* name, const double* data, hid_t space, hid_t plist) {
      cli::Hdf5Dataset dataset(H5Dcreate2(group.get(), name, H5T_IEEE_F64LE, space, H5P_DEFAULT, plist, H5P_DEFAULT),
                               "H5Dcreate2", name);
      cli::check_hdf5(H5Dwrite(dataset.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "H5Dwrite", name);
      cli::Hdf5Attribute units(H5Acreate2(dataset.get(), "units", text.get(), scalar.get(), H5P_DEFAULT, H5P_DEFAULT),
                               "H5Acreate2", name);
      const char* unit = "m";
      cli::check_hdf5(H5Awrite(units.get(), text.get(), &unit), "H5Awrite", name);
    };
    put("t", trajectory.t_s.data(), one.get(), dcpl.get());
    put("x", trajectory.x_m.data(), one.get(), dcpl.get());
    put("y", trajectory.y_m.data(), one.get(), dcpl.get());
    put("theta", trajectory.theta_rad.data(), one.get(), dcpl.get());
    put("vx", trajectory.vx_m_s.data(), one.get(), dcpl.get());
    put("vy", trajectory.vy_m_s.data(), one.get(), dcpl.get());
    put("omega", trajectory.omega_rad_s.data(), one.get(), dcpl.get());
    for (std::size_t i = 0; i < kSamples; ++i) {
      for (std::size_t k = 0; k < 3; ++k) rows[3 * i + k] = trajectory.wheel_speed_rad_s[k][i];
    }
    put("wheel_speed", rows.data(), three.get(), dcpl3.get());
  }
}

// The ten columns of every robot gathered into one robots x samples array per quantity.
template <class Put>
void per_quantity(const ts::ScenarioResult& result, Put&& put) {
  const std::size_t n = result.trajectories.size();
  std::vector<double> block(n * kSamples);
  for (std::size_t q = 0; q < 10; ++q) {
    for (std::size_t r = 0; r < n; ++r) {
      const ts::Trajectory& t = result.trajectories[r];
      const std::vector<double>* columns[] = {&t.t_s, &t.x_m, &t.y_m, &t.theta_rad, &t.vx_m_s, &t.vy_m_s,
                                              &t.omega_rad_s, &t.wheel_speed_rad_s[0], &t.wheel_speed_rad_s[1],
                                              &t.wheel_speed_rad_s[2]};
      std::copy(columns[q]->begin(), columns[q]->end(), block.begin() + static_cast<std::ptrdiff_t>(r * kSamples));
    }
    put(kQuantities[q], block, n);
  }
}

// NPY format 1.0: magic, version, header length, a Python dict padded to 64 bytes, the data.
// One file per quantity, `prefix` + name + ".npy".
void write_npy(const ts::ScenarioResult& result, const std::string& prefix) {
  per_quantity(result, [&](const char* name, const std::vector<double>& block, std::size_t robots) {
    std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(robots) + ", " +
                         std::to_string(kSamples) + "), }";
    header.resize(((header.size() + 11) / 64 + 1) * 64 - 11, ' ');
    header += '\n';
    const std::uint16_t length = static_cast<std::uint16_t>(header.size());
    std::FILE* f = std::fopen((prefix + name + ".npy").c_str(), "wb");
    std::fwrite("\x93NUMPY\x01\x00", 1, 8, f);
    std::fwrite(&length, 2, 1, f);
    std::fwrite(header.data(), 1, header.size(), f);
    std::fwrite(block.data(), sizeof(double), block.size(), f);
    std::fclose(f);
  });
}

template <class Write>
void timed(benchmark::State& state, const std::string& name, Write&& write) {
  const ts::ScenarioResult& result = result_of(static_cast<std::size_t>(state.range(0)));
  const std::string path = scratch(name);
  for (auto _ : state) write(result, path);
  // The file, or the files whose names start with `path` (npy).
  double bytes = 0;
  struct stat info {};
  if (stat(path.c_str(), &info) == 0) bytes += static_cast<double>(info.st_size);
  std::remove(path.c_str());
  for (const char* quantity : kQuantities) {
    const std::string part = path + quantity + ".npy";
    if (stat(part.c_str(), &info) == 0) bytes += static_cast<double>(info.st_size);
    std::remove(part.c_str());
  }
  state.counters["MB"] = bytes / 1e6;
}

void BM_Json(benchmark::State& s) { timed(s, "r.json", write_json); }
void BM_Hdf5(benchmark::State& s) {
  timed(s, "r.h5", [](const ts::ScenarioResult& r, const std::string& p) {
    cli::write_hdf5_result(p, r, {cli::Hdf5Layout::robots, 0.01, 2.0, "bench", "0"});
  });
}
void BM_Hdf5Compact(benchmark::State& s) {
  timed(s, "c.h5", [](const ts::ScenarioResult& r, const std::string& p) { write_hdf5_layout(r, p, H5D_COMPACT); });
}
void BM_Hdf5Chunked(benchmark::State& s) {
  timed(s, "k.h5", [](const ts::ScenarioResult& r, const std::string& p) { write_hdf5_layout(r, p, H5D_CHUNKED); });
}
void BM_Hdf5Columns(benchmark::State& s) {
  timed(s, "col.h5", [](const ts::ScenarioResult& r, const std::string& p) {
    cli::write_hdf5_result(p, r, {cli::Hdf5Layout::columns, 0.01, 2.0, "bench", "0"});
  });
}
void BM_Npy(benchmark::State& s) { timed(s, "npy-", write_npy); }

}  // namespace

#define TWOMR_RESULT_BENCH(fn) \
  BENCHMARK(fn)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime()->Iterations(1)

TWOMR_RESULT_BENCH(BM_Json);
TWOMR_RESULT_BENCH(BM_Hdf5);
TWOMR_RESULT_BENCH(BM_Hdf5Compact);
TWOMR_RESULT_BENCH(BM_Hdf5Chunked);
TWOMR_RESULT_BENCH(BM_Hdf5Columns);
TWOMR_RESULT_BENCH(BM_Npy);

int main(int argc, char** argv) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
