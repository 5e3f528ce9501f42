#pragma once
// Contact between robots and with the world (docs/model.md "Contact between bodies").
//
// The law, per touching pair, with delta the overlap of the footprints (m), delta_dot its rate and
// s_t the tangential slip of the two surfaces at the contact point:
//   F_n = max(0, k delta^n (1 + c delta_dot))                    Hunt-Crossley, never pulling
//   F_t = mu F_n (2/pi) atan(k_t s_t)                             the wheels' smoothed Coulomb law
// acting at the contact point, on the line between the centres (robot-robot) or along the normal to
// the element (robot-world): a force through each centre and a yaw torque from the tangential part.
// Stored energy k delta^(n+1)/(n+1); dissipated power (F_n - k delta^n) delta_dot + F_t s_t >= 0.
//
// A ContactIsland integrates a few robots that can touch as one system: their own states end to
// end, then the contact's states. The right-hand side is each robot's own plus the contact's
// wrench on its body port (RobotModel::add_body_wrench). The law has two implementations
// (docs/model.md "In the two models"): an island of Newton-Euler robots writes it out as forces
// (newton_euler_contact.cpp; its one state the dissipated energy); any other island runs it as a
// bond graph the engine compiles when the island forms (bond_graph_contact.cpp: per pair a
// one-sided C whose state is the overlap, a Hunt-Crossley R and a friction R, joined to the
// bodies by MTFs the geometry modulates; its states the overlaps and the engine's energy
// integrals). The Jacobian is each robot's analytic one on the diagonal plus the contact's by
// forward differences over the states of the robots touching something and the contact's own.
#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "twomr/ode/ode_system.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/world.hpp"

namespace twomr::sim {

// A body as the contact sees it through its port (RobotModel::body_motion), and what the contact
// gives it back (RobotModel::add_body_wrench).
struct BodyPort {
  double X = 0, Y = 0;    // centre (m), world frame
  double vX = 0, vY = 0;  // centre's velocity (m/s), world frame
  double omega = 0;       // yaw rate (rad/s)
  double radius = 0;      // footprint radius (m)
};
struct BodyWrench {
  double fX = 0, fY = 0;  // N, world frame, through the centre
  double tau = 0;         // N m
};

struct ContactForce {
  double normal_N = 0;      // F_n >= 0, pushing the bodies apart
  double tangential_N = 0;  // F_t, with the slip: on the first body along +tangent
  double dissipated_W = 0;  // power the contact takes out of the bodies beyond its stored energy
};

// The Newton-Euler model's law for one contact (newton_euler_contact.cpp); overlap_m <= 0 is no
// contact (all zero). The bond-graph robots' law is the engine's elements, not this function.
ContactForce contact_force(const ContactLaw& law, double overlap_m, double overlap_rate_m_s, double slip_m_s);
double contact_stored_energy_J(const ContactLaw& law, double overlap_m);

// The largest overlap (m) a body of mass m_kg approaching a rigid surface at speed v_m_s can reach,
// pushed on by a force of at most push_N besides the contact: the root of
// k delta^(n+1)/(n+1) = m v^2 / 2 + push_N delta (damping only lowers it).
double contact_penetration_bound_m(const ContactLaw& law, double m_kg, double v_m_s, double push_N);

// What touches what at a state: a robot pair (other_robot set) or a robot and world element.
struct Touch {
  std::size_t robot = 0;                   // member index
  std::optional<std::size_t> other_robot;  // member index (> robot), or none for a world element
  std::size_t element = 0;                 // world element index (world_element_name), if no other robot
  double overlap_m = 0;
};

// A pair an island's law watches: two members (other_robot set, > robot) or a member and a world
// element.
struct ContactPair {
  std::size_t robot = 0;                   // member index
  std::optional<std::size_t> other_robot;  // member index, or none for world element `element`
  std::size_t element = 0;
  bool operator==(const ContactPair&) const = default;
};
// Every pair of `members` members and every member with every element of the world, in the order
// an island watches them (by member, its robots before its elements).
std::vector<ContactPair> all_contact_pairs(const World& world, std::size_t members);

class ContactModel;
class CompiledBondGraph;

class ContactIsland final : public OdeSystem {
 public:
  // The members run in this order; their models must outlive the island. world: its elements and
  // the contact law (a world without elements still gives the law between robots).
  ContactIsland(const World& world, std::vector<RobotModel*> members);
  // The same watching only `pairs` (member indices). The contact bond graph has elements and a
  // state per pair watched, so an island watches what can touch (Simulation: within a few
  // samples) rather than every pair; the Newton-Euler contact watches every pair whatever it is
  // told, since it costs nothing apart.
  ContactIsland(const World& world, std::vector<RobotModel*> members, std::vector<ContactPair> pairs);
  ~ContactIsland() override;
  ContactIsland(const ContactIsland&) = delete;
  ContactIsland& operator=(const ContactIsland&) = delete;

  std::size_t member_count() const { return members_.size(); }
  RobotModel& member(std::size_t i) const { return *members_[i].model; }
  std::size_t offset(std::size_t i) const { return members_[i].offset; }  // first state of member i
  std::span<const double> member_state(std::span<const double> x, std::size_t i) const {
    return x.subspan(members_[i].offset, members_[i].size);
  }
  // The contact's own states follow the members': the overlaps and the engine's energy integrals
  // (bond graph), or the dissipated energy alone (Newton-Euler).
  std::size_t contact_offset() const { return contact_offset_; }
  std::size_t dissipated_index() const;  // the contact's dissipated energy (J), in x

  // The members' states end to end, then the contact's: overlaps from the members' geometry, the
  // dissipated energy dissipated_J.
  std::vector<double> join(const std::vector<std::span<const double>>& member_states, double dissipated_J) const;

  std::size_t state_size() const override { return n_; }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override;
  bool has_jacobian() const override { return true; }
  void jacobian(double t, std::span<const double> x, std::span<double> jac) override;
  std::vector<std::string> state_names() const override;
  double atol_scale(std::size_t index) const override;

  // The contact's energy: stored (the contacts' k delta^(n+1)/(n+1)), dissipated, and supplied
  // (the bodies' work on it). Bond graph: the engine's audit of the contact graph (stored energy
  // of its C's, its energy states); Newton-Euler: from the overlaps and its accumulator, with
  // supplied 0 (not tracked).
  EnergyState contact_energy(std::span<const double> x) const;
  double stored_energy_J(std::span<const double> x) const { return contact_energy(x).stored_J; }
  std::vector<Touch> touches(std::span<const double> x) const;
  // The engine's compiled contact graph, or nullptr for an island of Newton-Euler robots.
  const CompiledBondGraph* contact_bond_graph() const;
  // Whether the island's law sees every one of `pairs` (member indices).
  bool watches(std::span<const ContactPair> pairs) const;
  // The pairs it was made to watch (empty for a Newton-Euler island, which watches every pair):
  // what a checkpoint keeps to make the same island again.
  const std::vector<ContactPair>& watched_pairs() const { return pairs_; }

 private:
  struct Member {
    RobotModel* model = nullptr;
    std::size_t offset = 0, size = 0;
    double radius_m = 0;
  };
  // Adds the contact's contribution to xdot (every member's body rows and the contact's own
  // rows); returns whether any contact is active.
  bool add_contacts(double t, std::span<const double> x, std::span<double> xdot) const;
  std::vector<BodyPort> ports(std::span<const double> x) const;

  std::vector<Member> members_;
  std::vector<ContactPair> pairs_;  // watched, bond-graph contact only (Newton-Euler: every pair)
  std::size_t n_ = 0;
  std::size_t contact_offset_ = 0;
  std::unique_ptr<ContactModel> contact_;
  std::vector<double> member_jac_, base_, perturbed_, x_work_;  // workspaces, sized once
  mutable std::vector<BodyPort> ports_;
  mutable std::vector<BodyWrench> wrenches_;
  mutable std::vector<double> own_dot_;  // the contact's own derivatives
};

}  // namespace twomr::sim
