#pragma once
// The contact law of an island as one of two implementations (docs/model.md "Contact between
// bodies", "In the two models"), behind what ContactIsland needs of it. Internal to twomr_robot.
//
//   BondGraphContact    (bond_graph_contact.cpp) the law as bond-graph elements compiled by the
//                       engine: per pair a one-sided C (the overlap), a Hunt-Crossley R and a
//                       friction R, joined to the bodies' velocities by MTFs modulated by the
//                       geometry. Its states are the overlaps and the engine's energy integrals.
//   NewtonEulerContact  (newton_euler_contact.cpp) the law written out as forces from the
//                       geometry; its one state is the dissipated energy.
//
// Both see the bodies through their ports (RobotModel::body_motion), world frame, and give each
// body a wrench (force through its centre, world frame, and yaw torque) for add_body_wrench.
#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "twomr/robot/contact.hpp"
#include "twomr/robot/world.hpp"

namespace twomr::sim {

class CompiledBondGraph;

class ContactModel {
 public:
  virtual ~ContactModel() = default;
  // The contact's own states, after the members' in the island's state.
  virtual std::size_t state_size() const = 0;
  virtual std::vector<std::string> state_names() const = 0;
  virtual double atol_scale(std::size_t index) const = 0;
  virtual std::size_t dissipated_index() const = 0;  // among the contact's own states
  // The own states for bodies at `bodies` (overlaps from the geometry), with `dissipated_J`.
  virtual void initial_state(std::span<const BodyPort> bodies, double dissipated_J, std::span<double> own) const = 0;
  // Writes every body's wrench and the own states' derivatives; false if no contact is active.
  virtual bool forces(double t, std::span<const BodyPort> bodies, std::span<const double> own,
                      std::span<double> own_dot, std::span<BodyWrench> wrenches) = 0;
  virtual EnergyState energy(std::span<const BodyPort> bodies, std::span<const double> own) const = 0;
  virtual std::vector<Touch> touches(std::span<const BodyPort> bodies, std::span<const double> own) const = 0;
  // The own states (indices among them) the wrenches depend on now: the Jacobian's columns.
  virtual std::vector<std::size_t> active_states(std::span<const double> own) const = 0;
  // The engine's compiled contact graph, if the law is one (for its report and audit).
  virtual const CompiledBondGraph* bond_graph() const { return nullptr; }
};

// The bond graph has elements and a state for each pair in `pairs`, and sees only those; the
// Newton-Euler contact sees every pair of members and every member with every world element.
std::unique_ptr<ContactModel> make_bond_graph_contact(const World& world, std::span<const double> radii_m,
                                                      std::vector<ContactPair> pairs);
std::unique_ptr<ContactModel> make_newton_euler_contact(const World& world, std::span<const double> radii_m);

}  // namespace twomr::sim
