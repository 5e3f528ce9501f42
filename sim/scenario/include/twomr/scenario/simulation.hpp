#pragma once
// A simulation: several robots, each with its own model and integrator, advanced together on a
// common clock. Samples are recorded at exact multiples of sample_dt (k * sample_dt, never a running
// sum) from CVODE's dense output, so they never cut a step; at a command time the state is
// interpolated too and the solver restarts there with the new input. A simulation is not thread-safe:
// one caller (one strand) at a time. It may spread the robots of one advance over a ThreadPool;
// results are bit-identical whatever the number of threads.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "twomr/core/format.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/contact.hpp"
#include "twomr/robot/controller.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/world.hpp"

namespace twomr::sim {

class ThreadPool;
struct ContactIslands;
struct Island;

// What a command sets (docs/protocol.md "Command"): the wheels' input directly (open loop), a
// body velocity for the controller, or a path for its follower.
enum class CommandKind { input, velocity, waypoints };

struct Command {
  double t_s = 0;   // holds from this sim time until the next command
  Vec3 value{};     // input: wheel-shaft torque (N m) or armature voltage (V), per the robot's drive;
                    // velocity: [vx m/s, vy m/s, omega rad/s] in `frame`
  CommandKind kind = CommandKind::input;
  VelocityFrame frame = VelocityFrame::body;  // velocity only
  std::vector<Waypoint> waypoints{};          // waypoints only: world frame, at least one
  double speed_m_s = 0.3;                     // waypoints only: the speed it drives at, > 0
  double tolerance_m = 0.02;                  // waypoints only: how near counts as reached, > 0
};

struct RobotSpec {
  std::string id;
  std::string preset = "paper";
  std::map<std::string, double> params;  // overrides of the preset, by docs/model.md "Parameters" names
  Pose pose{0, 0, 0};
  Drive drive = Drive::torque;
  ModelKind model = ModelKind::bond_graph;
  std::vector<Command> commands;  // any order in the spec; sorted on creation
  ControllerConfig controller;    // the firmware's settings (docs/model.md "Control")
};

// docs/performance.md ("Durability") measures the cost of a re-init against the replay it bounds.
inline constexpr double kDefaultCheckpointInterval_s = 60.0;

struct SimulationConfig {
  std::string name;
  double sample_dt_s = 0.01;
  SolverOptions solver;
  std::vector<RobotSpec> robots;
  bool record_trajectory = true;  // false keeps only the current state (large batch benchmarks)
  // Walls, obstacles and the contact law (docs/model.md "Contact between bodies"). Without one,
  // robots pass through each other as they always have, on exactly the same path.
  std::optional<World> world;
  // Every robot's integrator is re-initialised at the sample nearest each multiple of this sim
  // time (s), so that a replay from the state kept there gives the same bits as the run that went
  // on (docs/protocol.md "Durability"); 0 turns checkpoints off. The default is the measured
  // choice of docs/performance.md ("Durability").
  double checkpoint_interval_s = kDefaultCheckpointInterval_s;
};

// What the robot's firmware shows (docs/protocol.md "Robot state").
struct ControlObservation {
  ControlMode mode = ControlMode::open_loop;  // what drives the wheels now
  Pose odometry{};                            // dead-reckoned [X m, Y m, theta rad], as of the last tick
  Vec3 target_rad_s{};                        // wheel-speed targets of the last tick; zero in open loop
  bool saturated = false;                     // an input is at its actuator limit (clipped)
};

struct RobotState {
  std::string id;
  double t_s = 0;
  RobotObservation obs;
  ControlObservation control;
};

// Columnar, one sample per sample_dt; docs/protocol.md "Trajectory".
struct Trajectory {
  std::string id;
  std::vector<double> t_s, x_m, y_m, theta_rad, vx_m_s, vy_m_s, omega_rad_s;
  std::array<std::vector<double>, 3> wheel_speed_rad_s;
  std::vector<double> odometry_x_m, odometry_y_m, odometry_theta_rad;  // the firmware's dead reckoning
  std::size_t size() const { return t_s.size(); }
};

// Something that happened to a robot at one instant of sim time (docs/protocol.md "Events"): a
// path follower reached a waypoint ("waypoint", index) or its last one ("arrived", index), or
// whatever later kinds name (a contact names the other robot in `with`). Events are kept for the
// simulation's life in the order of their times (equal times in robot order, then in the order
// they were found), and are the same on any number of threads and however a run is cut.
struct SimEvent {
  double t_s = 0;                     // when it happened (s)
  std::string robot;                  // the robot it happened to
  std::string event;                  // its kind: "waypoint", "arrived", ...
  std::optional<std::int64_t> index;  // the waypoint's position in its path, for the path events
  std::optional<std::string> with;    // the other robot, for events between two robots
};

// The spec's preset with its overrides, validated by resolve_robot_params; errors name fields
// under `path` (e.g. "robots[1]" gives "robots[1].params.m").
RobotParams resolve_params(const RobotSpec& spec, const std::string& path = "robot");

class UnknownRobot : public std::invalid_argument {
 public:
  explicit UnknownRobot(const std::string& id)
      : std::invalid_argument("unknown robot '" + id + "'"), id_(id) {}
  // The message lists the robots there are (sorted), and the nearest id if one is near.
  UnknownRobot(const std::string& id, const std::vector<std::string>& known)
      : std::invalid_argument(unknown_name_message("robot", id, known)), id_(id) {}
  const std::string& id() const { return id_; }

 private:
  std::string id_;
};

// The exact state of a simulation where its integrators have just been re-initialised (a
// checkpoint): restoring it there continues bit for bit like the run that went on. Everything that
// changes as a simulation runs belongs here (a controller's state too).
struct RobotCheckpoint {
  std::vector<double> x;          // the model's state vector at t (units per model)
  std::vector<Command> commands;  // the command in force at t, then those scheduled after (t_s set)
  double commands_done_s = 0;     // every command at or before this time has been applied
  ControlState control;           // the firmware's whole state (docs/model.md "Control")
};

// With a world: what the contact islands hold besides their members' states (which are the
// robots' x). An island's integrator is made anew from these at a restore, as if it had gone on.
struct IslandCheckpoint {
  std::vector<std::size_t> members;   // robot indices, ascending
  std::vector<double> contact_state;  // the island's states after its members' (overlaps, energies)
  std::vector<ContactPair> pairs;     // the pairs its law watches (member indices; empty: all)
  double max_step_s = 0;              // its integrator's largest step, fixed when the island was made
};

struct ContactCheckpoint {
  std::int64_t grouped_at = -1;    // sample index of the last regrouping (-1: none yet)
  std::int64_t regroup_after = 1;  // samples from it to the next (kQuietSamples when nothing is near)
  double retired_dissipated_J = 0; // what islands gone had dissipated
  std::vector<IslandCheckpoint> islands;                    // in island order
  std::vector<std::vector<std::size_t>> touching_robots;    // per robot, as of its island's last sample
  std::vector<std::vector<std::string>> touching_elements;  // per robot, world element names
};

struct SimulationCheckpoint {
  double t_s = 0;
  std::int64_t sample = 0;               // k of the last sample (at k * sample_dt)
  std::vector<RobotCheckpoint> robots;   // in robot_ids() order
  std::optional<ContactCheckpoint> contact;  // with a world only
};

class Simulation {
 public:
  // Validates everything (ids unique and non-empty, params, commands, sample_dt, solver);
  // throws InputError naming the field, e.g. "robots[1].params.m" or "robots[0].id".
  explicit Simulation(SimulationConfig config);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  const std::string& name() const;
  double t() const;               // current sim time (s)
  double sample_dt() const;
  const SolverOptions& solver() const;
  const std::optional<World>& world() const;  // walls, obstacles and contact law, if any (checked)
  const std::vector<std::string>& robot_ids() const;
  bool has_robot(const std::string& id) const;
  // The spec the robot was created with (commands sorted); later command() calls are not in it.
  const RobotSpec& robot_spec(const std::string& id) const;  // throws UnknownRobot
  Drive drive(const std::string& id) const;                   // throws UnknownRobot

  // Schedules a command holding from at_s (>= t(), else InputError("at")); one at the current time
  // applies at once. A later command at the same time replaces the earlier one.
  void command(const std::string& robot_id, double at_s, const Vec3& value);
  // Any command (its t_s is ignored: at_s says when). An input acts at once; a velocity or a path
  // is taken up by the first controller tick after at_s. Throws InputError naming the field
  // ("velocity", "waypoints[2][0]", "speed", "tolerance").
  void send_command(const std::string& robot_id, double at_s, const Command& command);
  // The waypoints of every path command the robot was given (in the spec, then live, in order).
  std::vector<Waypoint> waypoints(const std::string& robot_id) const;  // throws UnknownRobot
  // The firmware's whole state now (for snapshots and checks).
  const ControlState& control_state(const std::string& robot_id) const;  // throws UnknownRobot

  // Advances every robot to exactly t_end_s (> t()), recording samples on the way. A t_end_s
  // within round-off (1e-9 sample_dt) of a sample boundary is that boundary, so t() + dt lands on
  // it. A non-finite or past t_end_s is InputError("t_end"); callers name their own field (dt, until).
  // Where a run is cut into advances never changes a bit of it: the ends of advances, like the
  // samples, are dense output, not solver stops.
  // On a SolverError every robot is put back at the last sample time all of them reached, the
  // trajectory is cut there, and the error is rethrown with that time.
  void advance_to(double t_end_s, ThreadPool* pool = nullptr);
  void step(double dt_s, ThreadPool* pool = nullptr) { advance_to(t() + dt_s, pool); }
  // The next sample time strictly after t (k * sample_dt).
  double next_sample_time(double t_s) const;

  std::vector<RobotState> states() const;
  RobotState state(const std::string& robot_id) const;  // throws UnknownRobot
  // Samples with t >= since_s, every stride-th one (stride >= 1).
  Trajectory trajectory(const std::string& robot_id, double since_s = 0, std::size_t stride = 1) const;
  std::vector<Trajectory> trajectories(double since_s = 0, std::size_t stride = 1) const;
  // Every robot's samples moved out, in robot order (what trajectories() copies), for a caller
  // done with the simulation: the robots keep empty trajectories.
  std::vector<Trajectory> take_trajectories();
  IntegratorStats stats(const std::string& robot_id) const;

  // The state now (at a checkpoint time, exact: see SimulationCheckpoint); any time for hashing.
  SimulationCheckpoint checkpoint() const;
  // Puts every robot at the checkpoint's state and re-initialises its integrator there. The
  // trajectory starts again with the checkpoint's sample (older ones are the log's to replay).
  // Throws std::invalid_argument if it does not fit this simulation's robots.
  void restore(const SimulationCheckpoint& checkpoint);
  // Called on the advancing thread at every checkpoint time passed (after every robot got there).
  void on_checkpoint(std::function<void(const Simulation&)> listener);
  // Samples between checkpoints (0: none).
  std::int64_t checkpoint_every() const { return checkpoint_every_; }
  double checkpoint_interval() const { return config_.checkpoint_interval_s; }
  // Every event held, in order (see SimEvent): all of them, unless keep_latest_samples set a
  // window, in which case those from events_from() on.
  const std::vector<SimEvent>& events() const;
  // The time (s) from which events are held: 0, the checkpoint a restored simulation started
  // from, or, with a window, the time of the oldest sample held (older events go with the samples).
  double events_from() const { return events_from_s_; }
  // How many events were dropped so far (events()[i] is the (events_dropped() + i)-th found).
  std::uint64_t events_dropped() const { return events_dropped_; }
  // The events with t >= since_s, of one robot (as `robot` or as `with`) or of all (empty id).
  std::vector<SimEvent> events(double since_s, const std::string& robot_id = "") const;

  // From now on each robot keeps only its latest `samples_per_robot` samples (at least 1; the
  // default keeps all): older ones are dropped as time advances, each in constant time. What is
  // held after an advance is the latest samples whatever the cuts, and no sample's value changes.
  // Events older than the oldest sample held are dropped with them (events_from()).
  void keep_latest_samples(std::size_t samples_per_robot);
  // The most samples one robot holds at any moment (the window and the samples of one advance's
  // chunk before the oldest go); SIZE_MAX when it keeps them all.
  std::size_t max_samples_held() const;
  // The time of the oldest sample held (0 until samples are dropped; t() with none recorded).
  double first_sample_time() const;

 private:
  struct Robot;
  Robot& robot(const std::string& id) const;  // throws UnknownRobot
  // Times within round-off of a sample boundary are that boundary, so that t + dt lands on it.
  double snap_to_sample(double t_s) const;
  double time_tolerance(double t_s) const;
  // The last sample index k with k * sample_dt <= t_s (+ round-off).
  std::int64_t last_sample_at_or_before(double t_s) const;
  // Takes every robot through the samples k_first..k_last (none if k_last < k_first) and on to
  // t_end_s, each robot on its own (robot-major), spread over the pool.
  void advance_chunk(std::int64_t k_first, std::int64_t k_last, double t_end_s, ThreadPool* pool);
  // One robot's part of a chunk; exceptions are left in the robot for advance_chunk.
  void advance_robot(Robot& robot, std::int64_t k_first, std::int64_t k_last, double t_end_s) const;
  // Takes robot r to t_s: exact stops at its command times on the way, then dense output at t_s.
  void integrate_robot_to(Robot& robot, double t_s) const;
  // The same for a contact island (sim/scenario/src/contact_islands.hpp) and its members.
  void advance_island(Island& island, std::int64_t k_first, std::int64_t k_last, double t_end_s) const;
  void integrate_island_to(Island& island, double t_s) const;
  // Regroups the contact islands if the simulation is at a sample boundary where that is due.
  void regroup_if_due();
  // Adds events found while advancing, keeping the list in time order (stable among equal times);
  // events after a roll-back's time are dropped by the roll-back, not here.
  void merge_events(std::vector<SimEvent> found);

  SimulationConfig config_;
  ValidSolverOptions solver_;  // config_.solver, checked
  std::vector<std::string> ids_;
  std::vector<std::unique_ptr<Robot>> robots_;
  std::map<std::string, std::size_t> index_;  // robot id -> position in robots_
  double t_s_ = 0;
  std::int64_t last_sample_ = 0;  // k of the last sample all robots reached (at k * sample_dt)
  std::unique_ptr<ContactIslands> contact_;  // with a world only; destroyed before the robots
  std::int64_t checkpoint_every_ = 0;  // samples between checkpoints; 0: none
  std::function<void(const Simulation&)> checkpoint_listener_;
  std::vector<SimEvent> events_;  // in time order, those from events_from_s_ on
  double events_from_s_ = 0;
  std::uint64_t events_dropped_ = 0;
  bool windowed_ = false;  // keep_latest_samples was called: events follow the samples' window
  // With a window: drops the events older than the oldest sample held.
  void drop_old_events();
  // With a world, the events found after the last sample, until the next sample is reached: a
  // contact found there may have begun before them, and events_ only ever grows at its end.
  std::vector<SimEvent> held_events_;
};

// A scenario file (docs/protocol.md "Scenario"): a simulation config plus a duration.
struct Scenario {
  SimulationConfig config;
  double duration_s = 0;
};

struct ScenarioResult {
  std::string name;
  double t_s = 0;
  std::vector<RobotState> final_states;
  std::vector<Trajectory> trajectories;
  std::vector<SimEvent> events;  // every event of the run, in order
};

// Runs to the end; progress(fraction) is called now and then from the calling thread if given.
ScenarioResult run_scenario(const Scenario& scenario, ThreadPool* pool = nullptr,
                            const std::function<void(double)>& progress = {});

}  // namespace twomr::sim
