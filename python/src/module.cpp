// twomr._twomr: the compiled half of the Python package `twomr` (docs/python.md). It wraps the
// scenario library (Simulation, run_scenario) and the renderer; twomr/__init__.py re-exports it
// with the exception classes of twomr/_errors.py, which the C++ errors are translated into here.
//
// The GIL is released around everything that takes long (integration, scenario runs, pictures),
// so Python threads that step different simulations run on different cores. A Simulation may be
// shared between threads: a mutex per simulation puts its calls one after the other, and it is
// always taken with the GIL released, so a thread waiting for it never blocks the interpreter.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "convert.hpp"
#include "observed.hpp"
#include "twomr/scene/tracks.hpp"
#include "twomr/core/errors.hpp"
#include "twomr/core/format.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/render/errors.hpp"
#include "twomr/render/renderer.hpp"
#include "twomr/scenario/json.hpp"
#include "twomr/scenario/sim_log.hpp"
#include "twomr/scenario/simulation.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::python {
namespace {

// ---- errors ---------------------------------------------------------------------------------

// Sets the Python error to twomr._errors.<name>(*args).
void set_python_error(const char* name, const py::tuple& args) {
  const py::object type = py::module_::import("twomr._errors").attr(name);
  const py::object error = type(*args);
  PyErr_SetObject(type.ptr(), error.ptr());
}

// The message always names the field; most of the library's messages start with it already.
std::string with_field(const std::string& field, const std::string& message) {
  if (field.empty() || message.rfind(field, 0) == 0) return message;
  return field + ": " + message;
}

void set_input_error(const std::string& field, const std::string& message) {
  set_python_error("InputError", py::make_tuple(with_field(field, message), field));
}

void set_unknown_robot_error(const std::string& field, const std::string& message, const std::string& id) {
  set_python_error("UnknownRobotError", py::make_tuple(with_field(field, message), field, id));
}

void translate_exception(std::exception_ptr pointer) {
  try {
    if (pointer) std::rethrow_exception(pointer);
  } catch (const sim::UnknownRobot& e) {
    set_unknown_robot_error("robot", e.what(), e.id());
  } catch (const sim::InputError& e) {
    set_input_error(e.field(), e.what());
  } catch (const sim::SolverError& e) {
    set_python_error("SolverError", py::make_tuple(e.what(), e.t_reached_s(), e.cvode_flag()));
  } catch (const render::RenderError& e) {
    switch (e.kind()) {
      case render::RenderErrorKind::invalid_request:
      case render::RenderErrorKind::limit_exceeded:
        set_input_error(e.field(), e.what());
        return;
      case render::RenderErrorKind::unknown_robot:
        set_unknown_robot_error(e.field(), e.what(), "");
        return;
      case render::RenderErrorKind::backend:
        break;
    }
    set_python_error("RenderError", py::make_tuple(std::string("rendering failed: ") + e.what(), e.field()));
  }
}

// ---- values -----------------------------------------------------------------------------------

// An integer argument from 1 to `most`; `rule` says so in the error.
std::size_t read_count(py::handle value, const char* field, long long most, const char* rule) {
  const nlohmann::json j = to_json(value, field);
  if (!j.is_number_integer() || j.get<long long>() < 1 || j.get<long long>() > most) {
    throw sim::InputError(field, std::string(field) + " must be " + rule);
  }
  return static_cast<std::size_t>(j.get<long long>());
}

std::size_t read_threads(py::handle value) { return read_count(value, "threads", 1024, "an integer from 1 to 1024"); }

// A time argument (s), >= 0.
double read_time(py::handle value, const char* field) {
  const double t_s = to_number(value, field);
  if (t_s < 0) throw sim::InputError(field, std::string(field) + " must be >= 0");
  return t_s;
}

// The calling thread takes part in the work, so N threads need N - 1 workers.
std::unique_ptr<sim::ThreadPool> make_pool(std::size_t threads) {
  if (threads <= 1) return nullptr;
  return std::make_unique<sim::ThreadPool>(threads - 1);
}

// n rows of three columns, interleaved into one (n, 3) array.
py::array_t<double> rows_of_three(const std::vector<double>& a, const std::vector<double>& b,
                                  const std::vector<double>& c) {
  const std::size_t n = a.size();
  py::array_t<double> array({static_cast<py::ssize_t>(n), static_cast<py::ssize_t>(3)});
  double* out = array.mutable_data();
  for (std::size_t i = 0; i < n; ++i) {
    out[3 * i] = a[i];
    out[3 * i + 1] = b[i];
    out[3 * i + 2] = c[i];
  }
  return array;
}

struct PyTrajectory {
  std::string id;
  py::array_t<double> t, pose, velocity, wheel_speed, odometry;
  // The rest of the state at each sample: run_scenario's trajectories have them; a Simulation
  // records the motion only, and these stay None there.
  py::object current = py::none(), slip = py::none();
  py::object energy_stored = py::none(), energy_supplied = py::none(), energy_dissipated = py::none();

  explicit PyTrajectory(const sim::Trajectory& trajectory)
      : id(trajectory.id),
        t(column(trajectory.t_s)),
        pose(rows_of_three(trajectory.x_m, trajectory.y_m, trajectory.theta_rad)),
        velocity(rows_of_three(trajectory.vx_m_s, trajectory.vy_m_s, trajectory.omega_rad_s)),
        wheel_speed(rows_of_three(trajectory.wheel_speed_rad_s[0], trajectory.wheel_speed_rad_s[1],
                                  trajectory.wheel_speed_rad_s[2])),
        odometry(rows_of_three(trajectory.odometry_x_m, trajectory.odometry_y_m, trajectory.odometry_theta_rad)) {}

  PyTrajectory(const sim::Trajectory& trajectory, const StateColumns& states) : PyTrajectory(trajectory) {
    current = rows_of_three(states.current_A[0], states.current_A[1], states.current_A[2]);
    slip = rows_of_three(states.slip_m_s[0], states.slip_m_s[1], states.slip_m_s[2]);
    energy_stored = column(states.energy_stored_J);
    energy_supplied = column(states.energy_supplied_J);
    energy_dissipated = column(states.energy_dissipated_J);
  }

  py::ssize_t size() const { return t.shape(0); }
};

// Column k of an (n, 3) array, as a view.
py::object column_of(const py::array_t<double>& array, int k) {
  return array[py::make_tuple(py::slice(py::none(), py::none(), py::none()), k)];
}

// A trajectory's single-column views (properties, and the first columns of to_dataframe()).
struct ColumnView {
  const char* name;
  py::array_t<double> PyTrajectory::*array;
  int column;
  const char* doc;
};
constexpr ColumnView kColumnViews[] = {
    {"x", &PyTrajectory::pose, 0, "pose[:, 0] (m)."},         {"y", &PyTrajectory::pose, 1, "pose[:, 1] (m)."},
    {"theta", &PyTrajectory::pose, 2, "pose[:, 2] (rad)."},   {"vx", &PyTrajectory::velocity, 0, "velocity[:, 0] (m/s)."},
    {"vy", &PyTrajectory::velocity, 1, "velocity[:, 1] (m/s)."}, {"omega", &PyTrajectory::velocity, 2, "velocity[:, 2] (rad/s)."},
};

// The state columns only run_scenario's trajectories have (None in a Simulation's).
struct StateColumn {
  const char* name;
  py::object PyTrajectory::*values;
  bool per_wheel;  // (n, 3), else (n,)
  const char* doc;
};
constexpr StateColumn kStateColumns[] = {
    {"current", &PyTrajectory::current, true, "Armature currents (A) per sample, shape (n, 3); zero in torque drive."},
    {"slip", &PyTrajectory::slip, true,
     "Slip velocity (m/s) of each wheel along its drive direction per sample, shape (n, 3)."},
    {"energy_stored", &PyTrajectory::energy_stored, false, "Kinetic + magnetic energy (J) per sample, shape (n,)."},
    {"energy_supplied", &PyTrajectory::energy_supplied, false,
     "Energy supplied by the sources since t = 0 (J) per sample, shape (n,)."},
    {"energy_dissipated", &PyTrajectory::energy_dissipated, false,
     "Energy dissipated since t = 0 (J) per sample, shape (n,)."},
};

// prefix1..3: the three columns of an (n, 3) array, one per wheel.
void add_wheel_columns(py::dict& columns, const std::string& prefix, const py::array_t<double>& array) {
  for (int k = 0; k < 3; ++k) columns[py::str(prefix + std::to_string(k + 1))] = column_of(array, k);
}

// {id: convert(item)}, in the items' (the robots') order.
template <class Item, class Convert>
py::dict by_id(const std::vector<Item>& items, Convert&& convert) {
  py::dict out;
  for (const Item& item : items) out[py::str(item.id)] = convert(item);
  return out;
}

py::dict trajectories_dict(const std::vector<sim::Trajectory>& trajectories) {
  return by_id(trajectories, [](const sim::Trajectory& t) { return PyTrajectory(t); });
}

py::dict states_dict(const std::vector<sim::RobotState>& states) {
  return by_id(states, [](const sim::RobotState& state) { return state_dict(state); });
}

// docs/protocol.md "Events", as dicts.
py::list events_list(const std::vector<sim::SimEvent>& events) {
  py::list out;
  for (const sim::SimEvent& e : events) {
    py::dict event;
    event["t"] = e.t_s;
    event["robot"] = e.robot;
    event["event"] = e.event;
    if (e.index) event["index"] = *e.index;
    if (e.with) event["with"] = *e.with;
    out.append(std::move(event));
  }
  return out;
}

py::dict stats_dict(const sim::IntegratorStats& stats) {
  py::dict out;
  out["steps"] = stats.steps;
  out["rhs_evals"] = stats.rhs_evals;
  out["jacobian_evals"] = stats.jacobian_evals;
  out["nonlinear_iters"] = stats.nonlinear_iters;
  out["error_test_fails"] = stats.error_test_fails;
  out["reinits"] = stats.reinits;
  return out;
}

// ---- pictures ---------------------------------------------------------------------------------

// Immutable and safe to share between threads; each thread keeps its own off-screen context.
const render::Renderer& renderer() {
  static const render::Renderer instance{render::RenderOptions{}};
  return instance;
}

// render()'s title: the given string, or the default caption.
std::string caption(py::handle title, const std::string& fallback) {
  if (title.is_none()) return fallback;
  if (!PyUnicode_Check(title.ptr())) throw sim::InputError("title", "title must be a string");
  return title.cast<std::string>();
}

// The keyword arguments of render(), checked like sim.render's params (same field names).
render::RenderRequest render_request(int width, int height, py::handle robots, py::handle window,
                                     const std::string& title, const std::vector<std::string>& ids) {
  render::RenderRequest request;
  request.width_px = width;
  request.height_px = height;
  request.title = title;
  if (!robots.is_none()) {
    const nlohmann::json list = to_json(robots, "robots");
    if (!list.is_array()) throw sim::InputError("robots", "robots must be a list of robot ids");
    std::vector<std::string> selected;
    std::set<std::string> seen;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string field = "robots[" + std::to_string(i) + "]";
      if (!list[i].is_string()) throw sim::InputError(field, field + " must be a robot id (a string)");
      const std::string id = list[i].get<std::string>();
      if (std::find(ids.begin(), ids.end(), id) == ids.end()) {
        set_unknown_robot_error(field, "unknown robot '" + id + "'", id);
        throw py::error_already_set();
      }
      if (!seen.insert(id).second) throw sim::InputError(field, field + ": robot '" + id + "' is listed twice");
      selected.push_back(id);
    }
    request.robots = std::move(selected);
  }
  if (!window.is_none()) {
    const nlohmann::json corners = to_json(window, "window");
    if (!corners.is_array() || corners.size() != 4) {
      throw sim::InputError("window", "window must be [x0, y0, x1, y1] (4 numbers, metres)");
    }
    std::array<double, 4> box{};
    for (std::size_t k = 0; k < 4; ++k) {
      const std::string field = "window[" + std::to_string(k) + "]";
      if (!corners[k].is_number()) throw sim::InputError(field, field + " must be a number");
      box[k] = corners[k].get<double>();
      if (!std::isfinite(box[k])) throw sim::InputError(field, field + " must be finite");
    }
    // As sim.render checks it: the corner that is not beyond the other one is at fault.
    if (!(box[2] > box[0])) throw sim::InputError("window[2]", "window[2] (x1) must be greater than window[0] (x0)");
    if (!(box[3] > box[1])) throw sim::InputError("window[3]", "window[3] (y1) must be greater than window[1] (y0)");
    request.window_m = box;
  }
  return request;
}

py::bytes render_scene(const render::RenderRequest& request, const render::Scene& scene) {
  std::vector<std::uint8_t> png;
  {
    py::gil_scoped_release nogil;
    png = renderer().render_png(request, scene);
  }
  return py::bytes(reinterpret_cast<const char*>(png.data()), png.size());
}

// ---- run_scenario -------------------------------------------------------------------------------

struct PyResult {
  std::string name;
  double t = 0;
  py::dict trajectories;
  py::dict final;
  py::list events;  // [{t, robot, event, index?, with?}]
  render::Scene scene;  // for render(): tracks in the scenario's robot order, and its world
  std::vector<std::string> ids;
};

PyResult run_scenario_py(py::handle scenario_value, py::handle threads_value) {
  const nlohmann::json document = to_json(scenario_value, "");
  const sim::Scenario scenario = sim::parse_scenario(document);
  const std::size_t threads = read_threads(threads_value);
  ObservedRun run;
  render::Scene scene;
  {
    py::gil_scoped_release nogil;
    const std::unique_ptr<sim::ThreadPool> pool = make_pool(threads);
    run = run_observed(scenario, pool.get());
    scene = render::scene_from(run.result, scenario);
  }
  const sim::ScenarioResult& result = run.result;
  PyResult out;
  out.name = result.name;
  out.t = result.t_s;
  for (std::size_t i = 0; i < result.trajectories.size(); ++i) {
    out.trajectories[py::str(result.trajectories[i].id)] = PyTrajectory(result.trajectories[i], run.states[i]);
  }
  out.final = states_dict(result.final_states);
  out.events = events_list(result.events);
  out.scene = std::move(scene);
  for (const sim::RobotSpec& spec : scenario.config.robots) out.ids.push_back(spec.id);
  return out;
}

// ---- twomr.sweep's helpers ----------------------------------------------------------------------

// [(id, t, X, Y, theta, path_length_m, energy_supplied_J, energy_dissipated_J, max_slip_m_s)] per
// robot, in the scenario's order.
py::list summarize_py(py::handle scenario_value) {
  const sim::Scenario scenario = sim::parse_scenario(to_json(scenario_value, ""));
  std::vector<RunSummary> summaries;
  {
    py::gil_scoped_release nogil;
    summaries = summarize(scenario, nullptr);
  }
  py::list out;
  for (const RunSummary& s : summaries) {
    out.append(py::make_tuple(s.id, s.t_s, s.pose[0], s.pose[1], s.pose[2], s.path_length_m, s.energy_supplied_J,
                              s.energy_dissipated_J, s.max_slip_m_s));
  }
  return out;
}

// Reads the scenario as run_scenario would, without building or running anything.
void check_scenario_py(py::handle scenario_value) { sim::parse_scenario(to_json(scenario_value, "")); }

// ---- Simulation ----------------------------------------------------------------------------------

// The protocol version a log's header names: the server's (server/src/durability.cpp), so that a
// snapshot taken here is one sim.create {snapshot} takes, and the other way round.
constexpr int kLogProtocolVersion = 1;

// A snapshot's log replayed, refused as sim.create {snapshot} refuses one that does not reproduce.
sim::Replay replay_snapshot(const sim::Snapshot& snapshot, sim::ThreadPool* pool) {
  const std::string refused = "the snapshot does not reproduce with this module (twomr " + sim::program_version() +
                              "): it was made by another build, or edited; ";
  sim::Replay replay;
  try {
    replay = sim::replay_log(snapshot.log, sim::ReplayFrom::last_checkpoint, std::numeric_limits<double>::infinity(), pool);
  } catch (const sim::LogError& e) {
    throw sim::InputError("snapshot", refused + "snapshot.log[" + std::to_string(e.line() - 1) + "]: " + e.what());
  } catch (const std::invalid_argument& e) {
    throw sim::InputError("snapshot", refused + e.what());
  }
  const std::string hash = sim::state_hash(*replay.simulation);
  if (replay.simulation->t() != snapshot.t_s || hash != snapshot.state_hash) {
    throw sim::InputError("snapshot", refused + "its log replays to t = " + sim::format_number(replay.simulation->t()) +
                                          " s with state hash " + hash + ", the snapshot says t = " +
                                          sim::format_number(snapshot.t_s) + " s, " + snapshot.state_hash);
  }
  return replay;
}

class PySimulation {
 public:
  PySimulation(py::handle robots, py::handle sample_dt, py::handle solver, py::handle name, py::handle threads,
               py::handle world, py::handle checkpoint_interval) {
    py::dict config;
    config["robots"] = robots;
    if (!sample_dt.is_none()) config["sample_dt"] = sample_dt;
    if (!solver.is_none()) config["solver"] = solver;
    if (!name.is_none()) config["name"] = name;
    if (!world.is_none()) config["world"] = world;
    if (!checkpoint_interval.is_none()) config["checkpoint_interval"] = checkpoint_interval;
    sim::SimulationConfig parsed = sim::parse_simulation_config(to_json(config, ""), "");
    const std::size_t thread_count = read_threads(threads);
    threads_ = thread_count;
    py::gil_scoped_release nogil;
    simulation_ = std::make_unique<sim::Simulation>(std::move(parsed));
    pool_ = make_pool(thread_count);
    keep_log(std::make_unique<sim::SimLog>(*simulation_, kLogProtocolVersion));
  }

  // Runs f(simulation) with the GIL released and the simulation's mutex held; f must not touch
  // Python objects.
  template <class F>
  auto locked(F&& f) const {
    py::gil_scoped_release nogil;
    const std::lock_guard<std::mutex> lock(mutex_);
    return f(*simulation_);
  }

  // A simulation rebuilt from a log (fork, from_snapshot), going on with that log.
  PySimulation(std::unique_ptr<sim::Simulation> simulation, std::unique_ptr<sim::SimLog> log,
               std::unique_ptr<sim::ThreadPool> pool, std::size_t threads)
      : simulation_(std::move(simulation)), pool_(std::move(pool)), threads_(threads) {
    keep_log(std::move(log));
  }

  static std::unique_ptr<PySimulation> from_snapshot(py::handle snapshot_value, py::handle threads_value) {
    const sim::Snapshot snapshot = sim::parse_snapshot(to_json(snapshot_value, "snapshot"), "snapshot");
    const std::size_t threads = read_threads(threads_value);
    py::gil_scoped_release nogil;
    std::unique_ptr<sim::ThreadPool> pool = make_pool(threads);
    sim::Replay replay = replay_snapshot(snapshot, pool.get());
    return std::make_unique<PySimulation>(std::move(replay.simulation), std::make_unique<sim::SimLog>(snapshot.log),
                                          std::move(pool), threads);
  }

  // sim.snapshot's value, as Python objects (json.loads of its text: the numbers read back bit
  // for bit, as the log writes them).
  py::object snapshot() const {
    const std::string text = locked([&](sim::Simulation& s) {
      log_->flush(s);
      return log_->snapshot(s).dump();
    });
    return py::module_::import("json").attr("loads")(text);
  }

  // sim.fork's: a new simulation equal to this one at t (default now), replayed from this one's
  // log, off its lock (this simulation can go on meanwhile).
  std::unique_ptr<PySimulation> fork(py::handle t_value) const {
    const bool at_now = t_value.is_none();
    const double wanted_s = at_now ? 0.0 : to_number(t_value, "t");
    std::unique_ptr<sim::SimLog> copy;
    double now_s = 0;
    locked([&](sim::Simulation& s) {
      log_->flush(s);
      copy = std::make_unique<sim::SimLog>(*log_);
      now_s = s.t();
    });
    const double t_s = at_now ? now_s : wanted_s;
    if (t_s > now_s) {
      throw sim::InputError("t", "t = " + sim::format_number(t_s) + " s is after the simulation's time now (" +
                                     sim::format_number(now_s) + " s)");
    }
    if (t_s < copy->earliest_t()) {
      throw sim::InputError("t", "t = " + sim::format_number(t_s) + " s is before the earliest state the log holds (" +
                                     sim::format_number(copy->earliest_t()) + " s)");
    }
    py::gil_scoped_release nogil;
    std::unique_ptr<sim::ThreadPool> pool = make_pool(threads_);
    sim::Replay replay = sim::replay_log(*copy, sim::ReplayFrom::last_checkpoint, t_s, pool.get());
    auto forked = std::make_unique<sim::SimLog>(copy->prefix(replay.lines_used));
    if (replay.cut) {
      // The fork stands part way through an advance of the original: that advance, cut at t, is
      // the fork's own last record.
      forked->advanced(*replay.simulation, t_s, false);
      forked->flush(*replay.simulation);
    }
    return std::make_unique<PySimulation>(std::move(replay.simulation), std::move(forked), std::move(pool), threads_);
  }

  std::string state_hash() const {
    return locked([](sim::Simulation& s) { return sim::state_hash(s); });
  }

  double command(py::handle robot_value, py::handle torque, py::handle voltage, py::handle at, py::handle velocity,
                 py::handle frame, py::handle waypoints, py::handle speed, py::handle tolerance) {
    const std::string robot = robot_id(robot_value);
    if (!velocity.is_none() || !waypoints.is_none()) {
      if (!torque.is_none() || !voltage.is_none()) {
        throw sim::InputError(torque.is_none() ? "voltage" : "torque", "give one of torque, voltage, velocity or waypoints");
      }
      // The same reading as sim.command's: the fields as JSON, through the scenario layer's parser.
      nlohmann::json fields = nlohmann::json::object();
      const std::pair<const char*, py::handle> given[] = {
          {"velocity", velocity}, {"frame", frame}, {"waypoints", waypoints}, {"speed", speed}, {"tolerance", tolerance}};
      for (const auto& [name, value] : given) {
        if (!value.is_none()) fields[name] = to_json(value, name);
      }
      sim::JsonReader reader(fields, "");
      const std::optional<sim::Command> closed = sim::parse_closed_loop_command(reader);
      reader.finish();
      return apply_command(read_at(at), [&](sim::Simulation& s, double from) {
        s.drive(robot);  // UnknownRobot first, as the server answers
        s.send_command(robot, from, *closed);
        log_->command(s, robot, from, *closed);
      });
    }
    if (!torque.is_none() && !voltage.is_none()) {
      throw sim::InputError("voltage", "give torque or voltage, not both");
    }
    if (torque.is_none() && voltage.is_none()) {
      throw sim::InputError("torque", "one of torque or voltage is required");
    }
    const sim::Drive given = torque.is_none() ? sim::Drive::voltage : sim::Drive::torque;
    const std::string key = sim::to_string(given);
    const sim::Vec3 value = to_vec3(torque.is_none() ? voltage : torque, key);
    return apply_command(read_at(at), [&](sim::Simulation& s, double from) {
      const sim::Drive drive = s.drive(robot);  // UnknownRobot first, as the server answers
      if (drive != given) {
        throw sim::InputError(key, "robot '" + robot + "' is in " + sim::to_string(drive) + " drive: send " +
                                       sim::to_string(drive));
      }
      try {
        s.command(robot, from, value);
      } catch (const sim::InputError& e) {
        throw sim::InputError("at", e.what());
      }
      log_->command(s, robot, from, value);
    });
  }

  double step(py::handle dt_value) {
    const double dt = to_number(dt_value, "dt");
    if (!(dt > 0)) throw sim::InputError("dt", "dt must be > 0");
    return locked([&](sim::Simulation& s) {
      const double end = s.t() + dt;
      if (!std::isfinite(end) || !(end > s.t())) {
        throw sim::InputError("dt", "dt is too small to advance the simulation time");
      }
      try {
        s.advance_to(end, pool_.get());
      } catch (const sim::InputError& e) {
        throw sim::InputError("dt", e.what());
      } catch (const sim::SolverError&) {
        // The simulation is back at its last good sample: a replay must fail there too.
        log_->advanced(s, end, true);
        throw;
      }
      log_->advanced(s, end, false);
      return s.t();
    });
  }

  py::object state(py::handle robot) const {
    if (robot.is_none()) return states_dict(locked([](sim::Simulation& s) { return s.states(); }));
    const std::string id = robot_id(robot);
    return state_dict(locked([&](sim::Simulation& s) { return s.state(id); }));
  }

  PyTrajectory trajectory(py::handle robot, py::handle since, py::handle stride) const {
    const std::string id = robot_id(robot);
    const double since_s = read_since(since);
    const std::size_t every = read_stride(stride);
    return PyTrajectory(locked([&](sim::Simulation& s) { return s.trajectory(id, since_s, every); }));
  }

  py::dict trajectories(py::handle since, py::handle stride) const {
    const double since_s = read_since(since);
    const std::size_t every = read_stride(stride);
    return trajectories_dict(locked([&](sim::Simulation& s) { return s.trajectories(since_s, every); }));
  }

  py::bytes render(int width, int height, py::handle robots, py::handle window, py::handle title) const {
    const render::RenderRequest request =
        render_request(width, height, robots, window, caption(title, name()), robot_ids());
    // The samples are copied under the mutex; the drawing happens off the simulation.
    const render::Scene scene = locked([](sim::Simulation& s) { return render::scene_from(s); });
    return render_scene(request, scene);
  }

  py::list events(double since) const {
    return events_list(locked([&](sim::Simulation& s) { return s.events(since); }));
  }

  py::dict stats(py::handle robot) const {
    const std::string id = robot_id(robot);
    return stats_dict(locked([&](sim::Simulation& s) { return s.stats(id); }));
  }

  std::string drive(py::handle robot) const {
    const std::string id = robot_id(robot);
    return sim::to_string(locked([&](sim::Simulation& s) { return s.drive(id); }));
  }

  double t() const {
    return locked([](sim::Simulation& s) { return s.t(); });
  }
  // Fixed at creation: read without the mutex.
  const std::string& name() const { return simulation_->name(); }
  double sample_dt() const { return simulation_->sample_dt(); }
  const std::vector<std::string>& robot_ids() const { return simulation_->robot_ids(); }

 private:
  static std::string robot_id(py::handle robot) {
    if (!PyUnicode_Check(robot.ptr())) throw sim::InputError("robot", "robot must be a robot id (a string)");
    return robot.cast<std::string>();
  }
  static double read_since(py::handle since) { return read_time(since, "since"); }
  static std::size_t read_stride(py::handle stride) {
    return read_count(stride, "stride", std::numeric_limits<long long>::max(), "an integer >= 1");
  }
  static std::optional<double> read_at(py::handle at) {
    return at.is_none() ? std::nullopt : std::optional<double>(read_time(at, "at"));
  }

  // Applies a command from at_s (default now) with the lock held, logged as the server logs one:
  // apply(simulation, from) checks what it must and changes the simulation, or throws having
  // changed nothing. Returns the time the command holds from.
  template <class Apply>
  double apply_command(const std::optional<double>& at_s, Apply&& apply) const {
    return locked([&](sim::Simulation& s) {
      const double from = at_s.value_or(s.t());
      log_->flush(s);  // an advance not yet in the log goes before the command
      apply(s, from);
      return std::max(from, s.t());
    });
  }

  // The log listens to the simulation's checkpoints: both are on the heap, so their addresses
  // hold whatever happens to this object.
  void keep_log(std::unique_ptr<sim::SimLog> log) {
    log_ = std::move(log);
    log_->attach(*simulation_);
  }

  std::unique_ptr<sim::Simulation> simulation_;
  std::unique_ptr<sim::ThreadPool> pool_;
  std::size_t threads_ = 1;
  // The simulation's log (docs/protocol.md "Durability"), kept as the server keeps one, for
  // snapshot() and fork(); written only with mutex_ held.
  std::unique_ptr<sim::SimLog> log_;
  mutable std::mutex mutex_;
};

}  // namespace
// bondgraph.cpp: twomr.bondgraph_simulate's compiled half.
void register_bondgraph(py::module_& m);
}  // namespace twomr::python

namespace {

using namespace twomr::python;
using namespace pybind11::literals;

constexpr const char* kRunScenarioDoc = R"doc(run_scenario(scenario, threads=1) -> Result

Run a scenario to its end and return its Result.

scenario is a dict of the scenario file's shape (docs/protocol.md "Scenario"): {"name"?,
"description"?, "duration", "robots", "sample_dt"?, "solver"?, "world"?}, e.g. json.load() of one of
scenarios/*.json. It is checked by the same code as twomr-sim's and the server's, and the numbers
are bit for bit those of `twomr-sim run`. threads: robots advance on that many threads; the
result does not depend on it. The GIL is released while the scenario runs.

Raises InputError (a ValueError) naming the field at fault, e.g. "robots[0].params.m", and
SolverError if the integrator fails.)doc";

constexpr const char* kSimulationDoc = R"doc(Simulation(robots, *, sample_dt=0.01, solver=None, name="", threads=1, world=None, checkpoint_interval=60)

A simulation of several robots on one clock, as sim.create makes on the server: every robot starts
at rest at its pose at t = 0, and a sample of each is recorded at every multiple of sample_dt.

robots: a list of robot specs (dicts, docs/protocol.md "Robot spec"): {"id", "preset"?, "params"?,
"pose"?, "drive"?, "model"?, "commands"?}. solver: {"rtol"?, "atol"?, "max_step"?,
"max_num_steps"?, "analytic_jacobian"?}. threads: the robots of one step advance on that many
threads (the results do not depend on it). world: walls, obstacles and the contact law
(docs/protocol.md "World"); without it robots pass through each other. checkpoint_interval: the sim
time (s) between the checkpoints that snapshot() and fork() replay from (docs/protocol.md
"Durability"; 0 for none).

Methods release the GIL while they integrate or draw, so several Python threads can step several
simulations at once. One simulation may be shared by threads: its calls then run one at a time.)doc";

// render(width=800, height=800, *, robots=None, window=None, title=None) on a Result or a
// Simulation, which differ in what they draw and in the default caption.
template <class Class, class Render>
void def_render(Class& cls, Render&& render, const char* what, const char* default_title) {
  const std::string doc = std::string("render(width=800, height=800, *, robots=None, window=None, title=None) -> bytes\n\n") +
                          what +
                          "\nrobots: the ids to draw (default all); window: [x0, y0, x1, y1] in metres (default: fit "
                          "every\nsample); title: the caption (default " +
                          default_title + "). The GIL is released while drawing.";
  cls.def("render", std::forward<Render>(render), "width"_a = 800, "height"_a = 800, py::kw_only(),
          "robots"_a = py::none(), "window"_a = py::none(), "title"_a = py::none(), doc.c_str());
}

}  // namespace

PYBIND11_MODULE(_twomr, m) {
  m.doc() = "The compiled part of the twomr package; use `import twomr`.";
  // The docstrings start with hand-written signatures in Python terms; pybind11's own would name
  // the C++ types (handle) and repeat them.
  py::options options;
  options.disable_function_signatures();
  m.attr("__version__") = TWOMR_VERSION;
  py::register_exception_translator(&translate_exception);

  py::class_<PyTrajectory> trajectory(m, "Trajectory", R"doc(One robot's samples, one row per sample time.

Attributes are NumPy arrays: t (n,) in s; pose (n, 3) as [X m, Y m, theta rad] in the world frame;
velocity (n, 3) as [vx m/s, vy m/s, omega rad/s] in the body frame; wheel_speed (n, 3) in rad/s,
one column per wheel. x, y, theta, vx, vy and omega are views of single columns.

run_scenario's trajectories also have the rest of the state at each sample: current (n, 3) in A,
slip (n, 3) in m/s, energy_stored, energy_supplied and energy_dissipated (n,) in J. A Simulation
records the motion only: there these five are None.)doc");
  trajectory.def_readonly("id", &PyTrajectory::id, "The robot's id.")
      .def_readonly("t", &PyTrajectory::t, "Sample times (s), shape (n,).")
      .def_readonly("pose", &PyTrajectory::pose, "[X m, Y m, theta rad] per sample, shape (n, 3).")
      .def_readonly("velocity", &PyTrajectory::velocity,
                    "[vx m/s, vy m/s, omega rad/s] per sample, body frame, shape (n, 3).")
      .def_readonly("wheel_speed", &PyTrajectory::wheel_speed,
                    "Wheel shaft speeds (rad/s) per sample, shape (n, 3).")
      .def_readonly("odometry", &PyTrajectory::odometry,
                    "The firmware's dead-reckoned [X m, Y m, theta rad] per sample, shape (n, 3).")
      .def("__len__", &PyTrajectory::size, "The number of samples.")
      .def(
          "to_dataframe",
          [](const PyTrajectory& t) {
            py::dict columns;
            columns["t"] = t.t;
            for (const ColumnView& view : kColumnViews) columns[view.name] = column_of(t.*view.array, view.column);
            add_wheel_columns(columns, "wheel_speed_", t.wheel_speed);
            if (!t.current.is_none()) {
              add_wheel_columns(columns, "current_", t.current.cast<py::array_t<double>>());
              add_wheel_columns(columns, "slip_", t.slip.cast<py::array_t<double>>());
              for (const StateColumn& state : kStateColumns) {
                if (state.per_wheel) continue;
                columns[state.name] = t.*state.values;
              }
            }
            return py::module_::import("pandas").attr("DataFrame")(columns);
          },
          "to_dataframe() -> pandas.DataFrame\n\nThe samples as a pandas DataFrame: columns t, x, y, theta, vx, vy, omega, "
          "wheel_speed_1..3, and for run_scenario's trajectories current_1..3, slip_1..3, energy_stored, "
          "energy_supplied, energy_dissipated.")
      .def("__repr__", [](const PyTrajectory& t) {
        return "<twomr.Trajectory '" + t.id + "' with " + std::to_string(t.size()) + " samples>";
      });
  for (const StateColumn& state : kStateColumns) {
    trajectory.def_readonly(state.name, state.values,
                            (std::string(state.doc) + " None for a Simulation's trajectory (it records the motion "
                                                      "only).").c_str());
  }
  for (const ColumnView& view : kColumnViews) {
    trajectory.def_property_readonly(
        view.name, [view](const PyTrajectory& t) { return column_of(t.*view.array, view.column); }, view.doc);
  }

  py::class_<PyResult> result(m, "Result", R"doc(What run_scenario returns.

name: the scenario's name; t: the time reached (s); trajectories: {robot id: Trajectory};
final: {robot id: state dict}, with the members of the protocol's robot state: "id", "t",
"pose", "velocity", "wheel_speed", "current", "slip" (NumPy arrays of 3) and "energy"
({"dissipated", "stored", "supplied"} in J). Robots are in the scenario's order.)doc");
  result.def_readonly("name", &PyResult::name, "The scenario's name.")
      .def_readonly("t", &PyResult::t, "The time the run reached (s): the scenario's duration.")
      .def_readonly("trajectories", &PyResult::trajectories, "{robot id: Trajectory}, in the scenario's order.")
      .def_readonly("final", &PyResult::final, "{robot id: final state dict}, in the scenario's order.")
      .def_readonly("events", &PyResult::events,
                    "The run's events ({t, robot, event, index?, with?}: waypoint, arrived, ...), in time order.")
      .def("__repr__", [](const PyResult& r) {
        return "<twomr.Result '" + r.name + "' t=" + py::repr(py::float_(r.t)).cast<std::string>() + " with " +
               std::to_string(r.ids.size()) + " robots>";
      });

  def_render(result,
             [](const PyResult& r, int width, int height, py::handle robots, py::handle window, py::handle title) {
               return render_scene(render_request(width, height, robots, window, caption(title, r.name), r.ids),
                                   r.scene);
             },
             "The trajectories drawn from above as a PNG (docs/rendering.md), the picture `twomr-sim run --png`\n"
             "draws.",
             "the scenario's name");

  m.def("run_scenario", &run_scenario_py, "scenario"_a, "threads"_a = 1, kRunScenarioDoc);
  m.def("_summarize", &summarize_py, "scenario"_a,
        "_summarize(scenario) -> [(id, t, X, Y, theta, path_length_m, energy_supplied_J, energy_dissipated_J, "
        "max_slip_m_s)]\n\nThe scenario run to its end without trajectories; what twomr.sweep reports per robot.");
  m.def("_check_scenario", &check_scenario_py, "scenario"_a,
        "_check_scenario(scenario) -> None\n\nReads the scenario as run_scenario does (InputError naming the field), "
        "without running it.");

  py::class_<PySimulation> simulation(m, "Simulation", kSimulationDoc);
  simulation
      .def(py::init<py::handle, py::handle, py::handle, py::handle, py::handle, py::handle, py::handle>(), "robots"_a,
           py::kw_only(), "sample_dt"_a = py::none(), "solver"_a = py::none(), "name"_a = py::none(), "threads"_a = 1,
           "world"_a = py::none(), "checkpoint_interval"_a = py::none())
      .def_property_readonly("t", &PySimulation::t, "The current sim time (s).")
      .def_property_readonly("name", &PySimulation::name, "The simulation's name.")
      .def_property_readonly("sample_dt", &PySimulation::sample_dt, "The sample interval (s).")
      .def_property_readonly("robots", &PySimulation::robot_ids, "The robot ids, in the order given.")
      .def("command", &PySimulation::command, "robot"_a, py::kw_only(), "torque"_a = py::none(),
           "voltage"_a = py::none(), "at"_a = py::none(), "velocity"_a = py::none(), "frame"_a = py::none(),
           "waypoints"_a = py::none(), "speed"_a = py::none(), "tolerance"_a = py::none(),
           R"doc(command(robot, *, torque=None | voltage=None | velocity=None | waypoints=None, at=None, frame=None, speed=None, tolerance=None) -> float

Hold the robot's input at three numbers from time `at` (s, default now) until its next command:
wheel-shaft torques (N m) for a torque-drive robot, armature voltages (V) for a voltage-drive one;
give the one that matches the robot's drive. A command at the current time applies at once, a
later one is scheduled. Or hand the wheels to the robot's controller (docs/model.md "Control"):
velocity=[vx m/s, vy m/s, omega rad/s] in frame "body" (default) or "world", or
waypoints=[[x, y] or [x, y, theta], ...] (world frame, m, rad) driven through at up to speed (m/s,
default 0.3), each reached within tolerance (m, default 0.02); the controller takes them up at its
next tick. Returns the time it holds from.

Raises UnknownRobotError for an unknown robot, InputError naming "torque", "voltage", "velocity",
"frame", "waypoints[i][k]", "speed", "tolerance" or "at".)doc")
      .def("step", &PySimulation::step, "dt"_a,
           R"doc(step(dt) -> float

Advance every robot by dt seconds of sim time (recording samples on the way) and return the new
time, which is exactly t + dt (within round-off of a sample boundary: that boundary). The GIL is
released meanwhile.

Raises InputError("dt") for a dt that is not > 0 or too small to move the clock, and SolverError
if the integrator fails: the simulation is then back at error.t, the last sample time every
robot reached, and stays usable.)doc")
      .def("state", &PySimulation::state, "robot"_a = py::none(),
           R"doc(state(robot=None) -> dict

The robot's current state as a dict ("id", "t", "pose", "velocity", "wheel_speed", "current",
"slip" as NumPy arrays of 3, "energy" as {"dissipated", "stored", "supplied"}); without a robot,
{robot id: state dict} of every robot.)doc")
      .def("trajectory", &PySimulation::trajectory, "robot"_a, py::kw_only(), "since"_a = 0.0, "stride"_a = 1,
           R"doc(trajectory(robot, *, since=0.0, stride=1) -> Trajectory

The robot's samples with t >= since, every stride-th one.)doc")
      .def("trajectories", &PySimulation::trajectories, py::kw_only(), "since"_a = 0.0, "stride"_a = 1,
           "trajectories(*, since=0.0, stride=1) -> {robot id: Trajectory}")
      .def("events", &PySimulation::events, py::kw_only(), "since"_a = 0.0,
           "events(*, since=0.0) -> list: the events with t >= since ({t, robot, event, index?, with?}), in time order.")
      .def("stats", &PySimulation::stats, "robot"_a,
           "stats(robot) -> dict: the robot's integrator counters (steps, rhs_evals, jacobian_evals, ...).")
      .def("drive", &PySimulation::drive, "robot"_a, "drive(robot) -> 'torque' or 'voltage'.")
      .def("snapshot", &PySimulation::snapshot,
           R"doc(snapshot() -> dict

The simulation now as a self-contained value, sim.snapshot's (docs/protocol.md "Durability"):
{"format": "twomr-snapshot", "version", "t", "state_hash", "log": [...]}, plain JSON values
(json.dump writes it; the numbers read back bit for bit). Simulation.from_snapshot, or a server's
sim.create {snapshot}, of the same build rebuilds the simulation at t from it.)doc")
      .def_static("from_snapshot", &PySimulation::from_snapshot, "snapshot"_a, py::kw_only(), "threads"_a = 1,
                  R"doc(Simulation.from_snapshot(snapshot, *, threads=1) -> Simulation

The simulation a snapshot (snapshot(), or a server's sim.snapshot) holds, at its t, rebuilt by
replaying its log and checked against its state hash. Its trajectory starts at the snapshot's
checkpoint (t = 0 for a simulation younger than its checkpoint interval). The GIL is released
meanwhile.

Raises InputError naming the field ("snapshot.version", "snapshot.log[0]", ...), or "snapshot"
for one that does not reproduce (another build's, an edited one).)doc")
      .def("fork", &PySimulation::fork, "t"_a = py::none(),
           R"doc(fork(t=None) -> Simulation

A new simulation equal to this one at t (s, default now), going on independently: commands to
one never reach the other. "At t" holds every command given at a sim time <= t. It is replayed
from this simulation's log (at most one checkpoint interval of sim time), with the GIL released
and without holding this simulation's lock; its samples are this one's, bit for bit.

Raises InputError("t") for a t after now or before the earliest state the log holds.)doc")
      .def("state_hash", &PySimulation::state_hash,
           "state_hash() -> str: 64 hex digits (SHA-256) over the exact state now, as sim.state answers it: two "
           "simulations have the same hash exactly when their states are bit-identical.")
      .def("__repr__", [](const PySimulation& s) {
        std::string ids;
        for (const std::string& id : s.robot_ids()) ids += (ids.empty() ? "'" : ", '") + id + "'";
        return "<twomr.Simulation '" + s.name() + "' t=" + py::repr(py::float_(s.t())).cast<std::string>() +
               " robots=[" + ids + "]>";
      });
  def_render(simulation, &PySimulation::render,
             "The trajectories so far drawn from above as a PNG (docs/rendering.md), as sim.render draws them.",
             "the simulation's name");
  register_bondgraph(m);
}
