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
// A ContactIsland integrates a few robots that can touch as one system: their own states end to end,
// then the contact's dissipated energy; the right-hand side is each robot's own plus the contact
// forces on its body port (RobotModel::add_body_wrench). The Jacobian is each robot's analytic one
// on the diagonal plus the contact's by forward differences over the states of the robots touching
// something.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "twomr/ode/ode_system.hpp"
#include "twomr/robot/robot.hpp"
#include "twomr/robot/world.hpp"

namespace twomr::sim {

struct ContactForce {
  double normal_N = 0;      // F_n >= 0, pushing the bodies apart
  double tangential_N = 0;  // F_t, with the slip: on the first body along +tangent
  double dissipated_W = 0;  // power the contact takes out of the bodies beyond its stored energy
};

// The law for one contact; overlap_m <= 0 is no contact (all zero).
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

class ContactIsland final : public OdeSystem {
 public:
  // The members run in this order; their models must outlive the island. world: its elements and
  // the contact law (a world without elements still gives the law between robots).
  ContactIsland(const World& world, std::vector<RobotModel*> members);

  std::size_t member_count() const { return members_.size(); }
  RobotModel& member(std::size_t i) const { return *members_[i].model; }
  std::size_t offset(std::size_t i) const { return members_[i].offset; }  // first state of member i
  std::span<const double> member_state(std::span<const double> x, std::size_t i) const {
    return x.subspan(members_[i].offset, members_[i].size);
  }
  std::size_t dissipated_index() const { return n_ - 1; }

  // The members' states end to end, then the contact's dissipated energy.
  std::vector<double> join(const std::vector<std::span<const double>>& member_states, double dissipated_J) const;

  std::size_t state_size() const override { return n_; }
  void rhs(double t, std::span<const double> x, std::span<double> xdot) override;
  bool has_jacobian() const override { return true; }
  void jacobian(double t, std::span<const double> x, std::span<double> jac) override;
  std::vector<std::string> state_names() const override;
  double atol_scale(std::size_t index) const override;

  double stored_energy_J(std::span<const double> x) const;  // the contacts' k delta^(n+1)/(n+1), summed
  std::vector<Touch> touches(std::span<const double> x) const;

 private:
  struct Member {
    RobotModel* model = nullptr;
    std::size_t offset = 0, size = 0;
    double radius_m = 0;
  };
  // Adds the contact forces' contribution to xdot (every member's body rows and the dissipation
  // row); returns whether any contact is active.
  bool add_contacts(std::span<const double> x, std::span<double> xdot) const;

  const World& world_;
  std::vector<Member> members_;
  std::size_t n_ = 0;
  std::size_t elements_ = 0;
  std::vector<double> member_jac_, base_, perturbed_, x_work_;  // workspaces, sized once
};

}  // namespace twomr::sim
