// Simulation: robots with their own model and integrator on one clock.
//
// Each robot integrates on its own (robot-major) through a chunk of up to kChunkSamples samples,
// restarting at its own command times (state interpolated there, set_input, re-init) and taking
// its samples at k * sample_dt from CVODE's dense output, which never cuts a step: so neither the samples nor the
// ends of advances or chunks change a result. All robots finish a chunk before any starts the next
// (a barrier per chunk rather than per sample, so that a robot's data stays in cache for a chunk).
// Robots never share mutable state, so spreading them over threads cannot change a bit of the
// result. Each robot keeps its state at every sample of the chunk, so a solver failure puts every
// robot back at the last sample all of them reached.
#include "twomr/scenario/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <set>

#include "twomr/core/format.hpp"
#include "twomr/scenario/thread_pool.hpp"

namespace twomr::sim {
namespace {

std::string robot_path(std::size_t i) { return "robots[" + std::to_string(i) + "]"; }

void require_positive(double value, const std::string& field) {
  if (!(std::isfinite(value) && value > 0)) {
    throw InputError(field, field + " must be finite and > 0 (got " + format_number(value) + ")");
  }
}

void validate_value(const Vec3& value, const std::string& field) {
  for (std::size_t k = 0; k < 3; ++k) {
    if (!std::isfinite(value[k])) {
      throw InputError(field, "entry " + std::to_string(k) + " is not finite");
    }
  }
}

// The fields of a command by the names the protocol gives them, under `path` ("robots[0].commands[1]"
// or "" for sim.command's params); `input_field` is the drive's key ("torque" or "voltage").
void validate_command(const Command& command, const std::string& path, const std::string& input_field) {
  const std::string prefix = path.empty() ? "" : path + ".";
  switch (command.kind) {
    case CommandKind::input: validate_value(command.value, prefix + input_field); break;
    case CommandKind::velocity: validate_value(command.value, prefix + "velocity"); break;
    case CommandKind::waypoints: {
      if (command.waypoints.empty()) throw InputError(prefix + "waypoints", "waypoints must hold at least one [x, y] or [x, y, theta]");
      for (std::size_t i = 0; i < command.waypoints.size(); ++i) {
        const Waypoint& w = command.waypoints[i];
        const double values[3] = {w.x_m, w.y_m, w.theta_rad};
        for (std::size_t k = 0; k < 3; ++k) {
          if (!std::isfinite(values[k])) {
            const std::string field = prefix + "waypoints[" + std::to_string(i) + "][" + std::to_string(k) + "]";
            throw InputError(field, field + " is not finite");
          }
        }
      }
      require_positive(command.speed_m_s, prefix + "speed");
      require_positive(command.tolerance_m, prefix + "tolerance");
      break;
    }
  }
}

}  // namespace

RobotParams resolve_params(const RobotSpec& spec, const std::string& path) {
  return resolve_robot_params(spec.preset, spec.params, path).get();
}

// Samples per chunk: long enough that the barrier and the cache refill of a robot are paid rarely,
// short enough that the states kept for a roll-back stay small (kChunkSamples x state size).
constexpr std::int64_t kChunkSamples = 32;

struct Simulation::Robot {
  RobotSpec spec;                         // as created, commands sorted by time
  std::unique_ptr<RobotModel> model;      // destroyed after the integrator that refers to it
  std::unique_ptr<Integrator> integrator;
  std::map<double, Command> commands;  // from the one in force at the last sample on; time -> command
  double commands_done_s = 0;          // every command at or before this time has been applied
  ControlLaw law;                      // the firmware's constants
  ControlState control;                // the firmware's state now
  ControlState sample_control;         // at the last sample before the chunk, for roll-back
  std::vector<ControlState> chunk_controls;  // at each sample of the chunk so far
  std::vector<Waypoint> waypoints;     // of every path command given, in order
  std::vector<ControlEvent> tick_events;     // scratch for control_tick
  Trajectory trajectory;
  std::vector<double> sample_state;  // x at the last sample before the chunk, for roll-back
  std::vector<double> chunk_states;  // x at each sample of the chunk so far, one row per sample
  std::int64_t chunk_samples = 0;    // samples of the chunk this robot has reached
  std::size_t chunk_start_size = 0;  // trajectory samples before the chunk
  std::exception_ptr error;          // the failure that stopped it in the chunk, if any
  std::vector<SimEvent> chunk_events;  // found in the chunk so far, in time order

  // A command when its time comes: an input reaches the model at once (the caller restarts the
  // integrator); a velocity or a path waits for the next tick.
  bool apply(const Command& command, double t_s) {
    switch (command.kind) {
      case CommandKind::input:
        command_input(law, control, command.value);
        model->set_input(control.input);
        return true;
      case CommandKind::velocity:
        command_velocity(control, t_s, command.value, command.frame);
        return false;
      case CommandKind::waypoints:
        command_path(control, t_s, command.waypoints, command.speed_m_s, command.tolerance_m);
        return false;
    }
    return false;
  }

  ControlObservation control_observation() const {
    return ControlObservation{control.mode, control.odometry, control.target_rad_s, control.saturated_any()};
  }

  void record(double t_s, const RobotMotion& obs, bool keep_trajectory) {
    if (!keep_trajectory) return;
    trajectory.odometry_x_m.push_back(control.odometry[0]);
    trajectory.odometry_y_m.push_back(control.odometry[1]);
    trajectory.odometry_theta_rad.push_back(control.odometry[2]);
    trajectory.t_s.push_back(t_s);
    trajectory.x_m.push_back(obs.pose[0]);
    trajectory.y_m.push_back(obs.pose[1]);
    trajectory.theta_rad.push_back(obs.pose[2]);
    trajectory.vx_m_s.push_back(obs.velocity[0]);
    trajectory.vy_m_s.push_back(obs.velocity[1]);
    trajectory.omega_rad_s.push_back(obs.velocity[2]);
    for (std::size_t k = 0; k < 3; ++k) trajectory.wheel_speed_rad_s[k].push_back(obs.wheel_speed_rad_s[k]);
  }

  // Room for `more` samples in every column, so that recording them never moves a column. Growth
  // stays geometric, so that many short advances (a server's sim.step) do not copy each time.
  void reserve_samples(std::size_t more) {
    const std::size_t needed = trajectory.size() + more;
    if (trajectory.t_s.capacity() >= needed) return;
    const std::size_t capacity = std::max(needed, 2 * trajectory.t_s.capacity());
    for (auto* column : {&trajectory.t_s, &trajectory.x_m, &trajectory.y_m, &trajectory.theta_rad,
                         &trajectory.vx_m_s, &trajectory.vy_m_s, &trajectory.omega_rad_s, &trajectory.odometry_x_m,
                         &trajectory.odometry_y_m, &trajectory.odometry_theta_rad}) {
      column->reserve(capacity);
    }
    for (auto& column : trajectory.wheel_speed_rad_s) column.reserve(capacity);
  }

  // Keeps the first `keep` samples of the trajectory (every column, even if a failure left one
  // longer than the others).
  void cut_trajectory(std::size_t keep) {
    for (auto* column : {&trajectory.t_s, &trajectory.x_m, &trajectory.y_m, &trajectory.theta_rad,
                         &trajectory.vx_m_s, &trajectory.vy_m_s, &trajectory.omega_rad_s, &trajectory.odometry_x_m,
                         &trajectory.odometry_y_m, &trajectory.odometry_theta_rad}) {
      column->resize(keep);
    }
    for (auto& column : trajectory.wheel_speed_rad_s) column.resize(keep);
  }

  // Commands before the one in force at t can no longer matter, not even for a roll-back to t.
  void forget_commands_before(double t_s) {
    auto in_force = commands.upper_bound(t_s);
    if (in_force != commands.begin()) commands.erase(commands.begin(), std::prev(in_force));
  }
};

Simulation::Simulation(SimulationConfig config) : config_(std::move(config)) {
  require_positive(config_.sample_dt_s, "sample_dt");
  try {
    solver_ = ValidSolverOptions::check(config_.solver);
  } catch (const InputError& e) {
    throw e.within("solver");
  }

  // Everything is checked before any model is built, so a bad robot late in the list costs nothing.
  std::vector<ValidRobotParams> params;
  for (std::size_t i = 0; i < config_.robots.size(); ++i) {
    RobotSpec& spec = config_.robots[i];
    const std::string path = robot_path(i);
    if (spec.id.empty()) throw InputError(path + ".id", "robot id must not be empty");
    if (index_.count(spec.id) != 0) {
      throw InputError(path + ".id", "duplicate robot id '" + spec.id + "'");
    }
    index_.emplace(spec.id, i);
    params.push_back(resolve_robot_params(spec.preset, spec.params, path));
    for (std::size_t k = 0; k < 3; ++k) {
      if (!std::isfinite(spec.pose[k])) {
        throw InputError(path + ".pose", "pose entry " + std::to_string(k) + " is not finite");
      }
    }
    for (std::size_t j = 0; j < spec.commands.size(); ++j) {
      const Command& command = spec.commands[j];
      const std::string command_path = path + ".commands[" + std::to_string(j) + "]";
      if (!(std::isfinite(command.t_s) && command.t_s >= 0)) {
        throw InputError(command_path + ".t", command_path + ".t must be finite and >= 0 (got " +
                                                  format_number(command.t_s) + ")");
      }
      validate_command(command, command_path, to_string(spec.drive));
    }
    spec.controller.validate(path + ".controller");
    std::stable_sort(spec.commands.begin(), spec.commands.end(),
                     [](const Command& a, const Command& b) { return a.t_s < b.t_s; });
  }

  for (std::size_t i = 0; i < config_.robots.size(); ++i) {
    const RobotSpec& spec = config_.robots[i];
    auto robot = std::make_unique<Robot>();
    robot->spec = spec;
    robot->trajectory.id = spec.id;
    robot->model = make_robot_model(spec.model, spec.drive, params[i]);
    robot->law = make_control_law(params[i], spec.drive, spec.controller);
    robot->control = initial_control_state(spec.pose);
    // Sorted, so a later command at the same time replaces an earlier one.
    for (const Command& command : spec.commands) {
      robot->commands[snap_to_sample(command.t_s)] = command;
      if (command.kind == CommandKind::waypoints) {
        robot->waypoints.insert(robot->waypoints.end(), command.waypoints.begin(), command.waypoints.end());
      }
    }
    const std::vector<double> x0 = robot->model->initial_state(spec.pose);
    // The first tick (t = 0) comes before the commands at 0, as every tick comes before the
    // commands at its time.
    const RobotMotion motion0 = robot->model->observe_motion(0.0, x0);
    control_tick(robot->law, robot->control, 0.0, motion0.wheel_speed_rad_s, robot->tick_events);
    robot->model->set_input(Vec3{});
    if (auto at_zero = robot->commands.find(0.0); at_zero != robot->commands.end()) robot->apply(at_zero->second, 0.0);
    robot->integrator = std::make_unique<Integrator>(*robot->model, 0.0, x0, solver_, robot_cvode_kernels());
    robot->record(0.0, motion0, config_.record_trajectory);
    robot->sample_state = x0;
    robot->sample_control = robot->control;
    robot->chunk_states.resize(static_cast<std::size_t>(kChunkSamples) * x0.size());
    robot->chunk_controls.resize(static_cast<std::size_t>(kChunkSamples));
    ids_.push_back(spec.id);
    robots_.push_back(std::move(robot));
  }
}

Simulation::~Simulation() = default;

const std::string& Simulation::name() const { return config_.name; }
double Simulation::t() const { return t_s_; }
double Simulation::sample_dt() const { return config_.sample_dt_s; }
const SolverOptions& Simulation::solver() const { return config_.solver; }
const std::vector<std::string>& Simulation::robot_ids() const { return ids_; }
bool Simulation::has_robot(const std::string& id) const { return index_.count(id) != 0; }

Simulation::Robot& Simulation::robot(const std::string& id) const {
  const auto it = index_.find(id);
  if (it == index_.end()) throw UnknownRobot(id, ids_);
  return *robots_[it->second];
}

const RobotSpec& Simulation::robot_spec(const std::string& id) const { return robot(id).spec; }
Drive Simulation::drive(const std::string& id) const { return robot(id).spec.drive; }

double Simulation::time_tolerance(double t_s) const {
  return 1e-9 * config_.sample_dt_s + 8 * std::numeric_limits<double>::epsilon() * std::abs(t_s);
}

double Simulation::snap_to_sample(double t_s) const {
  const double k = std::round(t_s / config_.sample_dt_s);
  const double boundary = k * config_.sample_dt_s;
  return std::abs(t_s - boundary) <= time_tolerance(t_s) ? boundary : t_s;
}

double Simulation::next_sample_time(double t_s) const {
  const double dt = config_.sample_dt_s;
  const double tolerance = time_tolerance(t_s);
  double k = std::floor(t_s / dt) + 1;
  // The division may round across a boundary; settle k on the first boundary past t (+ round-off).
  while (k > 0 && (k - 1) * dt > t_s + tolerance) k -= 1;
  while (k * dt <= t_s + tolerance) k += 1;
  return k * dt;
}

void Simulation::command(const std::string& robot_id, double at_s, const Vec3& value) {
  Command input;
  input.value = value;
  send_command(robot_id, at_s, input);
}

void Simulation::send_command(const std::string& robot_id, double at_s, const Command& given) {
  Robot& r = robot(robot_id);
  if (!std::isfinite(at_s)) throw InputError("at", "command time must be finite");
  at_s = snap_to_sample(at_s);
  if (at_s < t_s_ && t_s_ - at_s <= time_tolerance(t_s_)) at_s = t_s_;
  if (at_s < t_s_) {
    throw InputError("at", "command time " + format_number(at_s) +
                               " s is before the simulation time " + format_number(t_s_) + " s");
  }
  validate_command(given, "", to_string(r.spec.drive));
  Command& command = r.commands[at_s] = given;
  command.t_s = at_s;
  if (command.kind == CommandKind::waypoints) {
    r.waypoints.insert(r.waypoints.end(), command.waypoints.begin(), command.waypoints.end());
  }
  if (at_s == t_s_) {
    if (r.apply(command, at_s)) r.integrator->reinit();
    r.commands_done_s = at_s;
  }
}

std::vector<Waypoint> Simulation::waypoints(const std::string& robot_id) const { return robot(robot_id).waypoints; }

const ControlState& Simulation::control_state(const std::string& robot_id) const { return robot(robot_id).control; }

std::int64_t Simulation::last_sample_at_or_before(double t_s) const {
  const double dt = config_.sample_dt_s;
  const double tolerance = time_tolerance(t_s);
  auto k = static_cast<std::int64_t>(std::floor(t_s / dt));
  // The division may round across a boundary; settle k on the last boundary at t (+ round-off).
  while (static_cast<double>(k + 1) * dt <= t_s + tolerance) k += 1;
  while (k > 0 && static_cast<double>(k) * dt > t_s + tolerance) k -= 1;
  return k;
}

void Simulation::advance_to(double t_end_s, ThreadPool* pool) {
  if (!std::isfinite(t_end_s)) throw InputError("t_end", "end time must be finite");
  t_end_s = snap_to_sample(t_end_s);
  if (t_end_s < t_s_ - time_tolerance(t_s_)) {
    throw InputError("t_end", "end time " + format_number(t_end_s) +
                                  " s is before the simulation time " + format_number(t_s_) + " s");
  }
  if (t_end_s / config_.sample_dt_s > 1e15) {
    throw InputError("t_end", "end time is too many samples away");
  }
  const std::int64_t k_end = last_sample_at_or_before(t_end_s);
  if (config_.record_trajectory && k_end > last_sample_) {
    for (auto& robot : robots_) robot->reserve_samples(static_cast<std::size_t>(k_end - last_sample_));
  }
  while (t_s_ < t_end_s) {
    const std::int64_t k_first = last_sample_ + 1;
    const std::int64_t k_last = std::min(k_end, k_first + kChunkSamples - 1);
    const double chunk_end = k_last == k_end ? t_end_s : static_cast<double>(k_last) * config_.sample_dt_s;
    advance_chunk(k_first, k_last, chunk_end, pool);
  }
}

void Simulation::integrate_robot_to(Robot& r, double t_s) const {
  Integrator& integrator = *r.integrator;
  // After a restart CVODE sizes its first step by the distance to the first output; the next
  // sample is that output whatever the caller's cut (in closed loop the next tick, if sooner).
  auto go_to = [&](double t_out_s) {
    double first_output = next_sample_time(integrator.t());
    if (r.control.mode != ControlMode::open_loop) {
      first_output = std::min(first_output, snap_to_sample(tick_time(r.law, r.control.next_tick)));
    }
    integrator.interpolate_to(t_out_s, std::numeric_limits<double>::infinity(), first_output);
  };
  // A command time is not a solver stop either: the step that crosses it used the old input all
  // along, so the state there is interpolated like any output, and a command given live at the
  // current time (which the solver may have stepped past) is bit-identical to a scheduled one.
  // Controller ticks are the same kind of point (k * control_period_s, snapped to a sample
  // boundary within round-off): the state is interpolated there, and the solver restarts only if
  // the tick changed the input. At equal times the tick comes first, then the commands, so a
  // velocity command given live at the current time (after the tick there) acts exactly as one
  // scheduled for that time: from the next tick.
  for (;;) {
    const double tick_s = snap_to_sample(tick_time(r.law, r.control.next_tick));
    const auto next_command = r.commands.upper_bound(r.commands_done_s);
    const bool command_due = next_command != r.commands.end() && next_command->first <= t_s;
    if (tick_s <= t_s && (!command_due || tick_s <= next_command->first)) {
      if (tick_s > integrator.t()) go_to(tick_s);
      const Vec3 wheels = r.model->observe_motion(tick_s, integrator.x()).wheel_speed_rad_s;
      r.tick_events.clear();
      if (control_tick(r.law, r.control, tick_s, wheels, r.tick_events)) {
        r.model->set_input(r.control.input);
        integrator.reinit();
      }
      for (const ControlEvent& e : r.tick_events) r.chunk_events.push_back(SimEvent{tick_s, r.spec.id, e.event, e.index, {}});
    } else if (command_due) {
      if (next_command->second.kind == CommandKind::input && next_command->first > integrator.t()) {
        go_to(next_command->first);
      }
      if (r.apply(next_command->second, next_command->first)) integrator.reinit();
      r.commands_done_s = next_command->first;
    } else {
      break;
    }
  }
  if (t_s > integrator.t()) go_to(t_s);
}

void Simulation::advance_robot(Robot& r, std::int64_t k_first, std::int64_t k_last, double t_end_s) const {
  r.chunk_samples = 0;
  r.chunk_events.clear();
  r.chunk_start_size = r.trajectory.size();
  r.error = nullptr;
  try {
    const std::size_t n = r.sample_state.size();
    for (std::int64_t k = k_first; k <= k_last; ++k) {
      const double t_k = static_cast<double>(k) * config_.sample_dt_s;
      integrate_robot_to(r, t_k);
      // solver.max_num_steps is a budget per sample interval: never split by an advance's end.
      r.integrator->reset_step_budget();
      const auto x = r.integrator->x();
      std::copy(x.begin(), x.end(), r.chunk_states.begin() + static_cast<std::ptrdiff_t>(r.chunk_samples * n));
      r.chunk_controls[static_cast<std::size_t>(r.chunk_samples)] = r.control;
      if (config_.record_trajectory) r.record(t_k, r.model->observe_motion(t_k, x), true);
      ++r.chunk_samples;
    }
    integrate_robot_to(r, t_end_s);
  } catch (...) {
    r.error = std::current_exception();
  }
}

void Simulation::advance_chunk(std::int64_t k_first, std::int64_t k_last, double t_end_s, ThreadPool* pool) {
  const std::size_t n = robots_.size();
  auto task = [&](std::size_t i) { advance_robot(*robots_[i], k_first, k_last, t_end_s); };
  if (pool != nullptr && n > 1) {
    pool->parallel_for(n, task);
  } else {
    for (std::size_t i = 0; i < n; ++i) task(i);
  }

  // The failure that came first in sim time decides where everyone goes back to (the lowest
  // index among equals, so the message is the same on any number of threads).
  std::optional<std::size_t> failed;
  for (std::size_t i = 0; i < n; ++i) {
    if (robots_[i]->error && (!failed || robots_[i]->chunk_samples < robots_[*failed]->chunk_samples)) failed = i;
  }
  // Robot by robot in index order, then stably by time: the order never depends on the threads.
  auto collect_events = [this](double up_to_s) {
    std::vector<SimEvent> found;
    for (auto& robot : robots_) {
      for (SimEvent& event : robot->chunk_events) {
        if (event.t_s <= up_to_s) found.push_back(std::move(event));
      }
      robot->chunk_events.clear();
    }
    merge_events(std::move(found));
  };
  if (!failed) {
    collect_events(std::numeric_limits<double>::infinity());
    if (k_last >= k_first) {
      last_sample_ = k_last;
      const double t_sample = static_cast<double>(last_sample_) * config_.sample_dt_s;
      for (auto& robot : robots_) {
        const std::size_t size = robot->sample_state.size();
        const auto row = robot->chunk_states.begin() + static_cast<std::ptrdiff_t>((robot->chunk_samples - 1) * size);
        std::copy(row, row + static_cast<std::ptrdiff_t>(size), robot->sample_state.begin());
        robot->sample_control = robot->chunk_controls[static_cast<std::size_t>(robot->chunk_samples - 1)];
        robot->forget_commands_before(t_sample);
      }
    }
    t_s_ = t_end_s;
    return;
  }

  // Back to the last sample every robot reached: the failed robot's last one.
  const std::int64_t reached = robots_[*failed]->chunk_samples;  // samples of this chunk all reached
  last_sample_ = k_first - 1 + reached;
  const double t_sample = static_cast<double>(last_sample_) * config_.sample_dt_s;
  collect_events(t_sample);
  for (auto& robot : robots_) {
    const std::size_t size = robot->sample_state.size();
    if (reached > 0) {
      const auto row = robot->chunk_states.begin() + static_cast<std::ptrdiff_t>((reached - 1) * size);
      std::copy(row, row + static_cast<std::ptrdiff_t>(size), robot->sample_state.begin());
      robot->sample_control = robot->chunk_controls[static_cast<std::size_t>(reached - 1)];
    }
    if (config_.record_trajectory) robot->cut_trajectory(robot->chunk_start_size + static_cast<std::size_t>(reached));
    robot->control = robot->sample_control;
    robot->commands_done_s = t_sample;
    robot->model->set_input(robot->control.input);
    robot->integrator->reset(t_sample, robot->sample_state);
    robot->forget_commands_before(t_sample);
  }
  t_s_ = t_sample;
  const std::exception_ptr error = robots_[*failed]->error;
  for (auto& robot : robots_) robot->error = nullptr;
  try {
    std::rethrow_exception(error);
  } catch (const SolverError& e) {
    throw SolverError("robot '" + ids_[*failed] + "': " + e.what() + "; every robot is back at t = " +
                          format_number(t_s_) + " s",
                      t_s_, e.cvode_flag());
  }
}

std::vector<RobotState> Simulation::states() const {
  std::vector<RobotState> result;
  result.reserve(robots_.size());
  for (const auto& robot : robots_) {
    result.push_back(RobotState{robot->spec.id, t_s_, robot->model->observe(t_s_, robot->integrator->x()),
                                robot->control_observation()});
  }
  return result;
}

RobotState Simulation::state(const std::string& robot_id) const {
  const Robot& r = robot(robot_id);
  return RobotState{r.spec.id, t_s_, r.model->observe(t_s_, r.integrator->x()), r.control_observation()};
}

Trajectory Simulation::trajectory(const std::string& robot_id, double since_s, std::size_t stride) const {
  const Robot& r = robot(robot_id);
  if (!std::isfinite(since_s)) throw InputError("since", "since must be finite");
  if (stride == 0) throw InputError("stride", "stride must be >= 1");
  const Trajectory& all = r.trajectory;
  Trajectory out;
  out.id = all.id;
  const auto first = std::lower_bound(all.t_s.begin(), all.t_s.end(), since_s - time_tolerance(since_s));
  for (auto i = static_cast<std::size_t>(first - all.t_s.begin()); i < all.size(); i += stride) {
    out.t_s.push_back(all.t_s[i]);
    out.x_m.push_back(all.x_m[i]);
    out.y_m.push_back(all.y_m[i]);
    out.theta_rad.push_back(all.theta_rad[i]);
    out.vx_m_s.push_back(all.vx_m_s[i]);
    out.vy_m_s.push_back(all.vy_m_s[i]);
    out.omega_rad_s.push_back(all.omega_rad_s[i]);
    for (std::size_t k = 0; k < 3; ++k) out.wheel_speed_rad_s[k].push_back(all.wheel_speed_rad_s[k][i]);
    out.odometry_x_m.push_back(all.odometry_x_m[i]);
    out.odometry_y_m.push_back(all.odometry_y_m[i]);
    out.odometry_theta_rad.push_back(all.odometry_theta_rad[i]);
  }
  return out;
}

std::vector<Trajectory> Simulation::trajectories(double since_s, std::size_t stride) const {
  std::vector<Trajectory> result;
  result.reserve(ids_.size());
  for (const std::string& id : ids_) result.push_back(trajectory(id, since_s, stride));
  return result;
}

std::vector<Trajectory> Simulation::take_trajectories() {
  std::vector<Trajectory> result;
  result.reserve(robots_.size());
  for (auto& robot : robots_) {
    result.push_back(std::move(robot->trajectory));
    robot->trajectory = Trajectory{};
    robot->trajectory.id = robot->spec.id;
  }
  return result;
}

IntegratorStats Simulation::stats(const std::string& robot_id) const {
  return robot(robot_id).integrator->stats();
}

const std::vector<SimEvent>& Simulation::events() const { return events_; }

std::vector<SimEvent> Simulation::events(double since_s, const std::string& robot_id) const {
  if (!std::isfinite(since_s)) throw InputError("since", "since must be finite");
  if (!robot_id.empty()) robot(robot_id);  // UnknownRobot for a robot there is not
  std::vector<SimEvent> out;
  const double from = since_s - time_tolerance(since_s);
  const auto first = std::lower_bound(events_.begin(), events_.end(), from,
                                      [](const SimEvent& e, double t) { return e.t_s < t; });
  for (auto it = first; it != events_.end(); ++it) {
    if (robot_id.empty() || it->robot == robot_id || (it->with && *it->with == robot_id)) out.push_back(*it);
  }
  return out;
}

void Simulation::merge_events(std::vector<SimEvent> found) {
  if (found.empty()) return;
  std::stable_sort(found.begin(), found.end(), [](const SimEvent& a, const SimEvent& b) { return a.t_s < b.t_s; });
  const auto old_size = static_cast<std::ptrdiff_t>(events_.size());
  events_.insert(events_.end(), std::make_move_iterator(found.begin()), std::make_move_iterator(found.end()));
  std::inplace_merge(events_.begin(), events_.begin() + old_size, events_.end(),
                     [](const SimEvent& a, const SimEvent& b) { return a.t_s < b.t_s; });
}

ScenarioResult run_scenario(const Scenario& scenario, ThreadPool* pool,
                            const std::function<void(double)>& progress) {
  require_positive(scenario.duration_s, "duration");
  Simulation sim(scenario.config);
  if (progress) {
    // Progress stops fall on sample boundaries, which leaves the result unchanged.
    progress(0.0);
    const double dt = sim.sample_dt();
    const auto samples = static_cast<std::int64_t>(std::floor(scenario.duration_s / dt));
    const std::int64_t chunks = std::min<std::int64_t>(100, samples);
    for (std::int64_t j = 1; j <= chunks; ++j) {
      const std::int64_t k = samples * j / chunks;
      sim.advance_to(static_cast<double>(k) * dt, pool);
      progress(std::min(1.0, sim.t() / scenario.duration_s));
    }
  }
  sim.advance_to(scenario.duration_s, pool);
  if (progress) progress(1.0);

  ScenarioResult result;
  result.name = sim.name();
  result.t_s = sim.t();
  result.final_states = sim.states();
  if (scenario.config.record_trajectory) result.trajectories = sim.take_trajectories();
  result.events = sim.events();
  return result;
}

}  // namespace twomr::sim
