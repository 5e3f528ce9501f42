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
#include <tuple>
#include <utility>

#include "contact_islands.hpp"
#include "sample_window.hpp"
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

// What the firmware of a robot that never had a velocity or path command can change: its odometry,
// its tick count and a raw input. Such a robot's roll-back copies keep only this; every other field
// of its ControlState is the same at every sample (open loop, no target, no path).
struct OpenLoopSample {
  std::int64_t next_tick = 0;
  Pose odometry{};
  Vec3 odometry_wheel_rad_s{};
  std::int32_t odometry_started = 0;
  std::int32_t saturated = 0;
  Vec3 input{};

  static OpenLoopSample of(const ControlState& c) {
    return {c.next_tick, c.odometry, c.odometry_wheel_rad_s, c.odometry_started, c.saturated, c.input};
  }
  void into(ControlState& c) const {
    c.next_tick = next_tick;
    c.odometry = odometry;
    c.odometry_wheel_rad_s = odometry_wheel_rad_s;
    c.odometry_started = odometry_started;
    c.saturated = saturated;
    c.input = input;
  }
};

struct Simulation::Robot {
  RobotSpec spec;                         // as created, commands sorted by time
  std::unique_ptr<RobotModel> model;      // destroyed after the integrator that refers to it
  std::unique_ptr<Integrator> integrator;
  std::map<double, Command> commands;  // from the one in force at the last sample on; time -> command
  double commands_done_s = 0;          // every command at or before this time has been applied
  ControlLaw law;                      // the firmware's constants
  ControlState control;                // the firmware's state now
  ControlState sample_control;         // at the last sample before the chunk, for roll-back
  std::vector<ControlState> chunk_controls;  // at each sample of the chunk so far, once closed_loop
  std::vector<OpenLoopSample> chunk_open_loop;  // the same until then (most robots never close a loop)
  bool closed_loop = false;            // a velocity or path command has been applied
  std::vector<Waypoint> waypoints;     // of every path command given, in order
  std::vector<ControlEvent> tick_events;     // scratch for control_tick
  std::int64_t tick_k = -1;            // the tick whose time tick_s holds (-1: none yet)
  double tick_s = 0;                   // the time of tick tick_k, snapped to a sample boundary
  // The motion observed by the tick at the end of the last integrate_robot_to, when a trajectory
  // is kept: that tick's wheel speeds are the observation's, so the sample there reuses it
  // (NaN time: none, or the state or input changed since).
  RobotMotion tick_motion;
  double tick_motion_t_s = std::numeric_limits<double>::quiet_NaN();
  SampleWindow samples;                // the recorded trajectory, or its latest window
  std::vector<double> sample_state;  // x at the last sample before the chunk, for roll-back
  std::vector<double> chunk_states;  // x at each sample of the chunk so far, one row per sample
  std::int64_t chunk_samples = 0;    // samples of the chunk this robot has reached
  std::uint64_t chunk_start_size = 0;  // samples recorded before the chunk (held or dropped)
  std::exception_ptr error;          // the failure that stopped it in the chunk, if any
  std::vector<SimEvent> chunk_events;  // found in the chunk so far, in time order

  // A command when its time comes: an input reaches the model at once (the caller restarts the
  // integrator); a velocity or a path waits for the next tick.
  bool apply(const Command& command, double t_s) {
    if (command.kind != CommandKind::input && !closed_loop) {
      // From now on the whole firmware state is kept per sample; the samples of this chunk so far
      // had only the open-loop part change, so they are the state now with that part put back.
      closed_loop = true;
      chunk_controls.assign(static_cast<std::size_t>(kChunkSamples), control);
      for (std::size_t j = 0; j < chunk_open_loop.size(); ++j) chunk_open_loop[j].into(chunk_controls[j]);
      chunk_open_loop = {};
    }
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

  void keep_control(std::int64_t j) {
    if (closed_loop) {
      chunk_controls[static_cast<std::size_t>(j)] = control;
    } else {
      chunk_open_loop[static_cast<std::size_t>(j)] = OpenLoopSample::of(control);
    }
  }
  // sample_control = the state kept at sample j of the chunk.
  void restore_sample_control(std::int64_t j) {
    if (closed_loop) {
      sample_control = chunk_controls[static_cast<std::size_t>(j)];
    } else {
      chunk_open_loop[static_cast<std::size_t>(j)].into(sample_control);
    }
  }

  ControlObservation control_observation() const {
    return ControlObservation{control.mode, control.odometry, control.target_rad_s, control.saturated_any()};
  }

  void record(double t_s, const RobotMotion& obs, bool keep_trajectory) {
    if (keep_trajectory) samples.push(t_s, obs, control.odometry);
  }

  // Keeps the samples recorded before the `keep`-th one (a roll-back within the chunk).
  void cut_trajectory(std::uint64_t keep) { samples.truncate_to_recorded(keep); }

  // Commands before the one in force at t can no longer matter, not even for a roll-back to t.
  void forget_commands_before(double t_s) {
    auto in_force = commands.upper_bound(t_s);
    if (in_force != commands.begin()) commands.erase(commands.begin(), std::prev(in_force));
  }
};

Simulation::Simulation(SimulationConfig config) : config_(std::move(config)) {
  require_positive(config_.sample_dt_s, "sample_dt");
  if (!(std::isfinite(config_.checkpoint_interval_s) && config_.checkpoint_interval_s >= 0)) {
    throw InputError("checkpoint_interval", "checkpoint_interval must be finite and >= 0 (got " +
                                                format_number(config_.checkpoint_interval_s) + ")");
  }
  if (config_.checkpoint_interval_s > 0) {
    checkpoint_every_ = std::max<std::int64_t>(
        1, std::llround(std::min(config_.checkpoint_interval_s / config_.sample_dt_s, 1e15)));
  }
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

  if (config_.world) check_world(*config_.world, config_.robots, params);

  for (std::size_t i = 0; i < config_.robots.size(); ++i) {
    const RobotSpec& spec = config_.robots[i];
    auto robot = std::make_unique<Robot>();
    robot->spec = spec;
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
    if (robot->closed_loop) {
      robot->chunk_controls.resize(static_cast<std::size_t>(kChunkSamples));
    } else {
      robot->chunk_open_loop.resize(static_cast<std::size_t>(kChunkSamples));
    }
    ids_.push_back(spec.id);
    robots_.push_back(std::move(robot));
  }
  if (config_.world) contact_ = std::make_unique<ContactIslands>(*config_.world, robots_.size());
}

Simulation::~Simulation() = default;

const std::string& Simulation::name() const { return config_.name; }
double Simulation::t() const { return t_s_; }
double Simulation::sample_dt() const { return config_.sample_dt_s; }
const SolverOptions& Simulation::solver() const { return config_.solver; }
const std::optional<World>& Simulation::world() const { return config_.world; }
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
    if (r.apply(command, at_s)) {
      r.integrator->reinit();
      if (contact_) {
        const std::ptrdiff_t island = contact_->island_of[index_.at(robot_id)];
        if (island >= 0) contact_->islands[static_cast<std::size_t>(island)].integrator->reinit();
      }
    }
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
  while (t_s_ < t_end_s) {
    const std::int64_t k_first = last_sample_ + 1;
    // With a world, robots are regrouped into contact islands at sample boundaries (every sample
    // while anything is near): a chunk ends at the next one.
    if (contact_) regroup_if_due();
    const std::int64_t span =
        contact_ ? std::clamp<std::int64_t>(contact_->grouped_at + contact_->regroup_after - last_sample_, 1, kChunkSamples)
                 : kChunkSamples;
    std::int64_t k_last = std::min(k_end, k_first + span - 1);
    // A checkpoint ends its chunk, exactly at its sample, so every robot stands there together.
    bool at_checkpoint = false;
    if (checkpoint_every_ > 0 && k_last >= k_first) {
      const std::int64_t next_checkpoint = (k_first + checkpoint_every_ - 1) / checkpoint_every_ * checkpoint_every_;
      if (next_checkpoint <= k_last) {
        k_last = next_checkpoint;
        at_checkpoint = true;
      }
    }
    // With a world a chunk that takes a sample ends there, so that the regrouping at that sample
    // comes before anything after it, wherever the advance ends.
    const bool to_end = k_last == k_end && !at_checkpoint && !(contact_ && k_last >= k_first);
    const double chunk_end = to_end ? t_end_s : static_cast<double>(k_last) * config_.sample_dt_s;
    advance_chunk(k_first, k_last, chunk_end, pool);
    if (at_checkpoint && checkpoint_listener_) checkpoint_listener_(*this);
  }
  drop_old_events();
}

void Simulation::drop_old_events() {
  if (!windowed_ || !config_.record_trajectory || robots_.empty()) return;
  const double oldest = first_sample_time();
  if (oldest <= events_from_s_) return;
  events_from_s_ = oldest;
  const auto first = std::lower_bound(events_.begin(), events_.end(), oldest,
                                      [](const SimEvent& e, double t) { return e.t_s < t; });
  events_dropped_ += static_cast<std::uint64_t>(first - events_.begin());
  events_.erase(events_.begin(), first);
}

void Simulation::integrate_robot_to(Robot& r, double t_s) const {
  Integrator& integrator = *r.integrator;
  r.tick_motion_t_s = std::numeric_limits<double>::quiet_NaN();
  // The next tick's time, worked out once per tick rather than at every pass of the loop below.
  auto next_tick_s = [&] {
    if (r.tick_k != r.control.next_tick) {
      r.tick_k = r.control.next_tick;
      r.tick_s = snap_to_sample(tick_time(r.law, r.tick_k));
    }
    return r.tick_s;
  };
  // After a restart CVODE sizes its first step by the distance to the first output; the next
  // sample is that output whatever the caller's cut (in closed loop the next tick, if sooner).
  // Between restarts the first output means nothing to CVODE, so it is not worked out.
  auto go_to = [&](double t_out_s) {
    double first_output = std::numeric_limits<double>::quiet_NaN();
    if (integrator.at_restart()) {
      first_output = next_sample_time(integrator.t());
      if (r.control.mode != ControlMode::open_loop) first_output = std::min(first_output, next_tick_s());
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
  // The commands do not change in here, only how far they are done: the next one is looked up
  // again only when one has been applied.
  auto next_command = r.commands.upper_bound(r.commands_done_s);
  for (;;) {
    const double tick_s = next_tick_s();
    const bool command_due = next_command != r.commands.end() && next_command->first <= t_s;
    if (tick_s <= t_s && (!command_due || tick_s <= next_command->first)) {
      if (tick_s > integrator.t()) go_to(tick_s);
      Vec3 wheels;
      if (config_.record_trajectory && tick_s == t_s) {
        r.tick_motion = r.model->observe_motion(tick_s, integrator.x());
        r.tick_motion_t_s = tick_s;
        wheels = r.tick_motion.wheel_speed_rad_s;
      } else {
        wheels = r.model->wheel_speeds(tick_s, integrator.x());
      }
      r.tick_events.clear();
      if (control_tick(r.law, r.control, tick_s, wheels, r.tick_events)) {
        r.model->set_input(r.control.input);
        integrator.reinit();
        r.tick_motion_t_s = std::numeric_limits<double>::quiet_NaN();
      }
      for (const ControlEvent& e : r.tick_events) r.chunk_events.push_back(SimEvent{tick_s, r.spec.id, e.event, e.index, {}});
    } else if (command_due) {
      if (next_command->second.kind == CommandKind::input && next_command->first > integrator.t()) {
        go_to(next_command->first);
      }
      if (r.apply(next_command->second, next_command->first)) integrator.reinit();
      r.commands_done_s = next_command->first;
      next_command = r.commands.upper_bound(r.commands_done_s);
      r.tick_motion_t_s = std::numeric_limits<double>::quiet_NaN();
    } else {
      break;
    }
  }
  if (t_s > integrator.t()) go_to(t_s);
}

void Simulation::integrate_island_to(Island& island, double t_s) const {
  Integrator& integrator = *island.integrator;
  auto go_to = [&](double t_out_s) {
    double first_output = next_sample_time(integrator.t());
    for (std::size_t i : island.members) {
      const Robot& r = *robots_[i];
      if (r.control.mode != ControlMode::open_loop) {
        first_output = std::min(first_output, snap_to_sample(tick_time(r.law, r.control.next_tick)));
      }
    }
    integrator.interpolate_to(t_out_s, std::numeric_limits<double>::infinity(), first_output);
  };
  // integrate_robot_to's ticks and commands, for every member on the one integrator: the earliest
  // first (the first member among equal times), within a robot the tick before its commands.
  for (;;) {
    double when = std::numeric_limits<double>::infinity();
    std::size_t who = 0;
    bool tick = false;
    for (std::size_t m = 0; m < island.members.size(); ++m) {
      const Robot& r = *robots_[island.members[m]];
      const double tick_s = snap_to_sample(tick_time(r.law, r.control.next_tick));
      const auto next_command = r.commands.upper_bound(r.commands_done_s);
      const bool command_due = next_command != r.commands.end() && next_command->first <= t_s;
      const bool tick_due = tick_s <= t_s && (!command_due || tick_s <= next_command->first);
      if (!tick_due && !command_due) continue;
      const double t_event = tick_due ? tick_s : next_command->first;
      if (t_event < when) {
        when = t_event;
        who = m;
        tick = tick_due;
      }
    }
    if (when == std::numeric_limits<double>::infinity()) break;
    Robot& r = *robots_[island.members[who]];
    if (tick) {
      if (when > integrator.t()) go_to(when);
      const Vec3 wheels = r.model->observe_motion(when, island.system->member_state(integrator.x(), who)).wheel_speed_rad_s;
      r.tick_events.clear();
      if (control_tick(r.law, r.control, when, wheels, r.tick_events)) {
        r.model->set_input(r.control.input);
        integrator.reinit();
      }
      for (const ControlEvent& e : r.tick_events) r.chunk_events.push_back(SimEvent{when, r.spec.id, e.event, e.index, {}});
    } else {
      const auto next_command = r.commands.upper_bound(r.commands_done_s);
      if (next_command->second.kind == CommandKind::input && next_command->first > integrator.t()) go_to(when);
      if (r.apply(next_command->second, when)) integrator.reinit();
      r.commands_done_s = when;
    }
  }
  if (t_s > integrator.t()) go_to(t_s);
}

void Simulation::advance_island(Island& island, std::int64_t k_first, std::int64_t k_last, double t_end_s) const {
  for (std::size_t i : island.members) {
    Robot& r = *robots_[i];
    r.chunk_samples = 0;
    r.chunk_events.clear();
    r.chunk_start_size = r.samples.recorded();
    r.error = nullptr;
  }
  try {
    for (std::int64_t k = k_first; k <= k_last; ++k) {
      const double t_k = static_cast<double>(k) * config_.sample_dt_s;
      integrate_island_to(island, t_k);
      island.integrator->reset_step_budget();
      const auto x = island.integrator->x();
      for (std::size_t m = 0; m < island.members.size(); ++m) {
        Robot& r = *robots_[island.members[m]];
        const auto state = island.system->member_state(x, m);
        std::copy(state.begin(), state.end(),
                  r.chunk_states.begin() + static_cast<std::ptrdiff_t>(r.chunk_samples * state.size()));
        r.keep_control(r.chunk_samples);
        if (config_.record_trajectory) r.record(t_k, r.model->observe_motion(t_k, state), true);
        ++r.chunk_samples;
      }
      const double t_before = static_cast<double>(k - 1) * config_.sample_dt_s;
      for (ContactChange& change : contact_changes(*contact_, island, x, ids_, t_before, t_k)) {
        robots_[change.robot]->chunk_events.push_back(
            SimEvent{change.t_s, ids_[change.robot], change.event, {}, change.with});
      }
      // As a lone robot's (advance_robot): the island's multistep history starts again at a
      // checkpoint, so that one made anew there from the checkpoint (restore) is the same run.
      if (checkpoint_every_ > 0 && k % checkpoint_every_ == 0) island.integrator->reinit();
    }
    integrate_island_to(island, t_end_s);
  } catch (...) {
    for (std::size_t i : island.members) robots_[i]->error = std::current_exception();
  }
}

void Simulation::advance_robot(Robot& r, std::int64_t k_first, std::int64_t k_last, double t_end_s) const {
  r.chunk_samples = 0;
  r.chunk_events.clear();
  r.chunk_start_size = r.samples.recorded();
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
      r.keep_control(r.chunk_samples);
      if (config_.record_trajectory) {
        r.record(t_k, r.tick_motion_t_s == t_k ? r.tick_motion : r.model->observe_motion(t_k, x), true);
      }
      ++r.chunk_samples;
      // The multistep history starts again here whether or not anyone restores, so a restore
      // from this sample's state is the same run (restore() re-initialises the same way).
      if (checkpoint_every_ > 0 && k % checkpoint_every_ == 0) r.integrator->reinit();
    }
    integrate_robot_to(r, t_end_s);
  } catch (...) {
    r.error = std::current_exception();
  }
}

void Simulation::regroup_if_due() {
  const double boundary = static_cast<double>(last_sample_) * config_.sample_dt_s;
  const bool due = contact_->grouped_at < 0 || last_sample_ >= contact_->grouped_at + contact_->regroup_after;
  if (t_s_ != boundary || !due || contact_->grouped_at == last_sample_) return;
  std::vector<RobotModel*> models;
  std::vector<Integrator*> own;
  for (auto& robot : robots_) {
    models.push_back(robot->model.get());
    own.push_back(robot->integrator.get());
  }
  regroup(*contact_, models, own, t_s_, config_.sample_dt_s, solver_);
  contact_->grouped_at = last_sample_;
}

void Simulation::advance_chunk(std::int64_t k_first, std::int64_t k_last, double t_end_s, ThreadPool* pool) {
  const std::size_t n = robots_.size();
  // With a world, the units of work are the robots in no island, then the islands.
  std::vector<std::size_t> units;
  std::vector<Integrator*> own;
  std::pair<std::vector<std::vector<std::size_t>>, std::vector<std::vector<std::string>>> touching_before;
  if (contact_) {
    for (auto& robot : robots_) own.push_back(robot->integrator.get());
    for (std::size_t i = 0; i < n; ++i) {
      if (contact_->island_of[i] < 0) units.push_back(i);
    }
    for (std::size_t k = 0; k < contact_->islands.size(); ++k) units.push_back(n + k);
    touching_before = {contact_->touching_robots, contact_->touching_elements};
  }
  auto task = [&](std::size_t u) {
    if (!contact_) return advance_robot(*robots_[u], k_first, k_last, t_end_s);
    if (units[u] < n) return advance_robot(*robots_[units[u]], k_first, k_last, t_end_s);
    advance_island(contact_->islands[units[u] - n], k_first, k_last, t_end_s);
  };
  const std::size_t tasks = contact_ ? units.size() : n;
  if (pool != nullptr && tasks > 1) {
    pool->parallel_for(tasks, task);
  } else {
    for (std::size_t u = 0; u < tasks; ++u) task(u);
  }

  // The failure that came first in sim time decides where everyone goes back to (the lowest
  // index among equals, so the message is the same on any number of threads).
  std::optional<std::size_t> failed;
  for (std::size_t i = 0; i < n; ++i) {
    if (robots_[i]->error && (!failed || robots_[i]->chunk_samples < robots_[*failed]->chunk_samples)) failed = i;
  }
  // Robot by robot in index order, then stably by time: the order never depends on the threads.
  // With a world, the events after the last sample wait for the next one (held_events_), which
  // may find a contact that began before them.
  auto collect_events = [this](double up_to_s, double held_after_s) {
    std::vector<SimEvent> found = std::move(held_events_);
    held_events_.clear();
    for (auto& robot : robots_) {
      for (SimEvent& event : robot->chunk_events) found.push_back(std::move(event));
      robot->chunk_events.clear();
    }
    std::vector<SimEvent> now;
    for (SimEvent& event : found) {
      if (event.t_s > up_to_s) continue;
      (event.t_s > held_after_s ? held_events_ : now).push_back(std::move(event));
    }
    merge_events(std::move(now));
  };
  if (!failed) {
    const std::int64_t sample_now = k_last >= k_first ? k_last : last_sample_;
    collect_events(std::numeric_limits<double>::infinity(),
                   contact_ ? static_cast<double>(sample_now) * config_.sample_dt_s
                            : std::numeric_limits<double>::infinity());
    if (k_last >= k_first) {
      last_sample_ = k_last;
      const double t_sample = static_cast<double>(last_sample_) * config_.sample_dt_s;
      for (auto& robot : robots_) {
        const std::size_t size = robot->sample_state.size();
        const auto row = robot->chunk_states.begin() + static_cast<std::ptrdiff_t>((robot->chunk_samples - 1) * size);
        std::copy(row, row + static_cast<std::ptrdiff_t>(size), robot->sample_state.begin());
        robot->restore_sample_control(robot->chunk_samples - 1);
        robot->forget_commands_before(t_sample);
        robot->samples.trim();
      }
    }
    t_s_ = t_end_s;
    if (contact_) hand_back_states(*contact_, own);
    return;
  }
  if (contact_) {
    dissolve_all(*contact_);  // every robot goes back on its own; the next advance regroups
    contact_->grouped_at = -1;
    std::tie(contact_->touching_robots, contact_->touching_elements) = std::move(touching_before);
  }

  // Back to the last sample every robot reached: the failed robot's last one.
  const std::int64_t reached = robots_[*failed]->chunk_samples;  // samples of this chunk all reached
  last_sample_ = k_first - 1 + reached;
  const double t_sample = static_cast<double>(last_sample_) * config_.sample_dt_s;
  collect_events(t_sample, t_sample);
  for (auto& robot : robots_) {
    const std::size_t size = robot->sample_state.size();
    if (reached > 0) {
      const auto row = robot->chunk_states.begin() + static_cast<std::ptrdiff_t>((reached - 1) * size);
      std::copy(row, row + static_cast<std::ptrdiff_t>(size), robot->sample_state.begin());
      robot->restore_sample_control(reached - 1);
    }
    if (config_.record_trajectory) {
      robot->cut_trajectory(robot->chunk_start_size + static_cast<std::uint64_t>(reached));
      robot->samples.trim();
    }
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
  return r.samples.extract(r.spec.id, since_s - time_tolerance(since_s), stride);
}

std::vector<Trajectory> Simulation::trajectories(double since_s, std::size_t stride) const {
  std::vector<Trajectory> result;
  result.reserve(ids_.size());
  for (const std::string& id : ids_) result.push_back(trajectory(id, since_s, stride));
  return result;
}

std::vector<Trajectory> Simulation::take_trajectories() {
  // Moved out of each robot's window (copied only from a ring), so that the caller holds the only
  // copy: a large result never holds two.
  std::vector<Trajectory> result;
  result.reserve(ids_.size());
  for (const std::string& id : ids_) {
    Robot& r = robot(id);
    result.push_back(r.samples.take(r.spec.id));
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
  const double from = since_s - time_tolerance(since_s);  // events_ starts at events_from_s_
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

void Simulation::keep_latest_samples(std::size_t samples_per_robot) {
  // A chunk records up to kChunkSamples before its trim: the ring has room for them.
  for (auto& robot : robots_) robot->samples.set_window(samples_per_robot, static_cast<std::size_t>(kChunkSamples));
  windowed_ = true;
  drop_old_events();
}

std::size_t Simulation::max_samples_held() const {
  return robots_.empty() ? 0 : robots_.front()->samples.capacity();
}

double Simulation::first_sample_time() const {
  if (robots_.empty() || robots_.front()->samples.size() == 0) return t_s_;
  return robots_.front()->samples.t_at(0);
}

SimulationCheckpoint Simulation::checkpoint() const {
  SimulationCheckpoint out;
  out.t_s = t_s_;
  out.sample = last_sample_;
  out.robots.reserve(robots_.size());
  for (const auto& robot : robots_) {
    RobotCheckpoint r;
    const auto x = robot->integrator->x();
    r.x.assign(x.begin(), x.end());
    // The command in force now and the ones after it: older ones can no longer matter.
    auto it = robot->commands.upper_bound(t_s_);
    if (it != robot->commands.begin()) --it;
    for (; it != robot->commands.end(); ++it) r.commands.push_back(it->second);
    r.commands_done_s = robot->commands_done_s;
    r.control = robot->control;
    out.robots.push_back(std::move(r));
  }
  if (contact_) out.contact = save_contact(*contact_);
  return out;
}

void Simulation::restore(const SimulationCheckpoint& checkpoint) {
  if (checkpoint.robots.size() != robots_.size()) {
    throw std::invalid_argument("the checkpoint holds " + std::to_string(checkpoint.robots.size()) +
                                " robots, the simulation " + std::to_string(robots_.size()));
  }
  if (!std::isfinite(checkpoint.t_s) || checkpoint.t_s < 0 || checkpoint.sample < 0 ||
      last_sample_at_or_before(checkpoint.t_s) != checkpoint.sample) {
    throw std::invalid_argument("the checkpoint's time " + format_number(checkpoint.t_s) + " s and sample " +
                                std::to_string(checkpoint.sample) + " do not agree");
  }
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    const RobotCheckpoint& saved = checkpoint.robots[i];
    if (saved.x.size() != robots_[i]->sample_state.size()) {
      throw std::invalid_argument("robot '" + ids_[i] + "': the checkpoint's state has " +
                                  std::to_string(saved.x.size()) + " entries, the model " +
                                  std::to_string(robots_[i]->sample_state.size()));
    }
    for (double v : saved.x) {
      if (!std::isfinite(v)) throw std::invalid_argument("robot '" + ids_[i] + "': the checkpoint's state is not finite");
    }
    for (const Command& command : saved.commands) {
      if (!std::isfinite(command.t_s)) throw std::invalid_argument("robot '" + ids_[i] + "': a command time is not finite");
      validate_command(command, "commands", to_string(robots_[i]->spec.drive));
    }
  }
  if (checkpoint.contact.has_value() != (contact_ != nullptr)) {
    throw std::invalid_argument(contact_ ? "the checkpoint has no contact islands, the simulation has a world"
                                         : "the checkpoint has contact islands, the simulation has no world");
  }
  if (contact_) check_contact_checkpoint(*contact_, *checkpoint.contact);
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    Robot& r = *robots_[i];
    const RobotCheckpoint& saved = checkpoint.robots[i];
    r.commands.clear();
    for (const Command& command : saved.commands) r.commands[command.t_s] = command;
    r.commands_done_s = saved.commands_done_s;
    r.control = saved.control;
    r.sample_control = saved.control;
    // The checkpoint does not say whether the robot's firmware ever closed its loop, so a restored
    // robot keeps the whole firmware state per sample (the open-loop copies are only a saving).
    if (!r.closed_loop) {
      r.closed_loop = true;
      r.chunk_controls.assign(static_cast<std::size_t>(kChunkSamples), r.control);
      r.chunk_open_loop = {};
    }
    r.model->set_input(r.control.input);
    r.sample_state = saved.x;
    r.integrator->reset(checkpoint.t_s, saved.x);
    r.cut_trajectory(0);
    const double t_sample = static_cast<double>(checkpoint.sample) * config_.sample_dt_s;
    if (config_.record_trajectory && t_sample == checkpoint.t_s) {
      r.record(t_sample, r.model->observe_motion(t_sample, saved.x), true);
    }
  }
  if (contact_) {
    std::vector<RobotModel*> models;
    std::vector<std::span<const double>> states;
    for (std::size_t i = 0; i < robots_.size(); ++i) {
      models.push_back(robots_[i]->model.get());
      states.push_back(checkpoint.robots[i].x);
    }
    restore_contact(*contact_, *checkpoint.contact, models, states, checkpoint.t_s, solver_);
  }
  t_s_ = checkpoint.t_s;
  last_sample_ = checkpoint.sample;
  events_dropped_ += events_.size();
  events_.clear();
  events_from_s_ = checkpoint.t_s;
  held_events_.clear();
}

void Simulation::on_checkpoint(std::function<void(const Simulation&)> listener) {
  checkpoint_listener_ = std::move(listener);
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
