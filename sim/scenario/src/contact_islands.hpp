#pragma once
// Contact islands of a Simulation with a world (docs/model.md "Contact between bodies", "Islands").
//
// At every sample boundary t_k the robots are grouped by a rule that depends on their states at t_k
// only, so it gives the same groups however a run is cut and on any number of threads:
//   reach_i = r_i + (2 |v_i| + kSlackSpeed) dt + a_i dt^2 / 2,  a_i = (mu_w + mu_r) g
// (the speed a robot can gain in a sample from its wheels: the ground's friction is all that pushes
// it, besides contact, which only happens inside an island; see kQuietSamples for the regroupings
// skipped when nothing is near). Robots i and j are in one island when
// their centres are closer than reach_i + reach_j (transitively); a robot is in an island (alone if
// need be) when an element of the world is closer than reach_i. Robots in no island stay on their
// own integrator, untouched, exactly as without a world. An island whose members are the same as
// at the previous boundary, and which watches every pair that can touch in the next sample
// (kWatchSamples), goes on with its own integrator; any other is made anew from its
// members' states at t_k, and a robot that leaves an island restarts its own integrator there.
// Islands are ordered by their lowest robot index, members by index.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "contact_times.hpp"
#include "twomr/ode/integrator.hpp"
#include "twomr/robot/contact.hpp"
#include "twomr/robot/world.hpp"
#include "twomr/scenario/simulation.hpp"

namespace twomr::sim {

// Added to twice a robot's speed when its reach is computed: room for what a contact inside its
// island gives it during the sample.
constexpr double kSlackSpeed_m_s = 0.5;
// When no robot can reach another or an element within this many samples (the reach above with
// their time in place of dt), the next regrouping is that many samples on: a sparse swarm then
// advances in chunks as long as it does without a world.
constexpr std::int64_t kQuietSamples = 32;
// An island's contact law watches the pairs of its members (and member-element pairs) that the rule
// lets touch within this many samples; it goes on while it watches every pair that can touch
// within the next sample, and is made anew (watching the pairs of this horizon) when not.
constexpr std::int64_t kWatchSamples = 4;

struct Island {
  std::vector<std::size_t> members;  // robot indices, ascending
  std::unique_ptr<ContactIsland> system;
  std::unique_ptr<ContactCrossings> crossings;  // watches the integrator's steps for contact times
  std::unique_ptr<Integrator> integrator;  // destroyed before what it integrates and what watches it
  double max_step_s = 0;                   // the integrator's largest step (kept for checkpoints)
  Island() = default;
  Island(Island&&) = default;
  Island& operator=(Island&&) = default;
  ~Island() {
    integrator.reset();
    crossings.reset();
    system.reset();
  }
};

struct ContactIslands {
  ContactIslands(const World& world_, std::size_t robots)
      : world(world_), island_of(robots, -1), touching_robots(robots), touching_elements(robots) {}
  World world;  // the islands' systems refer to it: a ContactIslands never moves (held by pointer)
  std::vector<Island> islands;
  std::vector<std::ptrdiff_t> island_of;  // per robot: index into islands, or -1
  std::int64_t grouped_at = -1;           // sample index of the last regrouping
  std::int64_t regroup_after = 1;         // samples from the last regrouping to the next
  double retired_dissipated_J = 0;        // what islands gone had dissipated
  // Per robot, what it touched at its island's last sample: robot indices and world element
  // names, sorted. Each island writes only its own members' entries.
  std::vector<std::vector<std::size_t>> touching_robots;
  std::vector<std::vector<std::string>> touching_elements;
};

// A contact begun or ended: "contact" or "separated", for `robot`, with the other robot's id or the
// element's name, at the time the overlap crossed zero (contact_times.hpp).
struct ContactChange {
  std::size_t robot = 0;
  std::string event;
  std::string with;
  double t_s = 0;
};

// What changed in the island's members' contacts at the state x of the sample t_s, against their
// last sample (t_before_s); updates the members' touching sets and forgets the island's crossings
// up to t_s. In member order, robots before elements, each sorted; each change at the time its
// overlap crossed zero in (t_before_s, t_s].
std::vector<ContactChange> contact_changes(ContactIslands& contact, const Island& island, std::span<const double> x,
                                           const std::vector<std::string>& ids, double t_before_s, double t_s);

// With a world, robots start apart: no two footprints overlap and none overlaps a wall, an obstacle
// or an arena side. Throws InputError("robots[i].pose") naming the other robot or the element.
void check_start_poses(const World& world, std::span<const Pose> poses, std::span<const double> radii_m,
                       std::span<const std::string> ids);

// The world (validate_world, under "world") and the robots' start poses in it (check_start_poses).
void check_world(World& world, const std::vector<RobotSpec>& robots, const std::vector<ValidRobotParams>& params);

// The groups of the rule above (islands of one or more robots), given each robot's model and state.
std::vector<std::vector<std::size_t>> contact_groups(const World& world, std::span<RobotModel* const> models,
                                                     std::span<const std::span<const double>> states,
                                                     double sample_dt_s, std::int64_t horizon_samples);

// Regroups at the sample boundary t_s: `own` are the robots' own integrators, at t_s. Islands kept
// go on; islands dissolved hand their members' states back to the robots' own integrators
// (reset at t_s); new islands start from the own integrators' states. The islands' integrators
// get `solver` with a largest step that never lets a body cross a small part of its radius in one
// step, so that no contact is stepped over.
void regroup(ContactIslands& contact, std::span<RobotModel* const> models, std::span<Integrator* const> own, double t_s,
             double sample_dt_s, const ValidSolverOptions& solver);

// After an advance: every island member's own integrator holds the island's state at its time, so
// that reading a robot's state needs no island.
void hand_back_states(ContactIslands& contact, std::span<Integrator* const> own);

// Drops every island, handing its members' states back (after a roll-back, which resets them anyway).
void dissolve_all(ContactIslands& contact);

// The islands' part of a checkpoint, and back: restore_contact makes every island's integrator
// anew at t_s from its members' states (`states`, by robot) and its saved dissipation, with the
// largest step it had, which continues as the integrator re-initialised there would. Throws
// std::invalid_argument for a checkpoint that does not fit (members out of range or shared,
// unknown element names).
ContactCheckpoint save_contact(const ContactIslands& contact);
void check_contact_checkpoint(const ContactIslands& contact, const ContactCheckpoint& saved);
void restore_contact(ContactIslands& contact, const ContactCheckpoint& saved, std::span<RobotModel* const> models,
                     std::span<const std::span<const double>> states, double t_s, const ValidSolverOptions& solver);

}  // namespace twomr::sim
