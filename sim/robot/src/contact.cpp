// The contact island (twomr/robot/contact.hpp): the members' own dynamics and the contact's, the
// law run by one of its two implementations (contact_model.hpp).
#include "twomr/robot/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "contact_model.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {

double contact_penetration_bound_m(const ContactLaw& law, double m_kg, double v_m_s, double push_N) {
  const double kinetic_J = 0.5 * m_kg * v_m_s * v_m_s;
  auto excess = [&](double d) { return contact_stored_energy_J(law, d) - kinetic_J - push_N * d; };
  double hi = 1e-6;
  while (excess(hi) < 0) hi *= 2;
  double lo = 0;
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    (excess(mid) < 0 ? lo : hi) = mid;
  }
  return hi;
}

std::vector<ContactPair> all_contact_pairs(const World& world, std::size_t members) {
  const std::size_t elements = world_element_count(world);
  std::vector<ContactPair> pairs;
  for (std::size_t i = 0; i < members; ++i) {
    for (std::size_t j = i + 1; j < members; ++j) pairs.push_back({i, j, 0});
    for (std::size_t e = 0; e < elements; ++e) pairs.push_back({i, std::nullopt, e});
  }
  return pairs;
}

ContactIsland::ContactIsland(const World& world, std::vector<RobotModel*> members)
    : ContactIsland(world, members, all_contact_pairs(world, members.size())) {}

ContactIsland::ContactIsland(const World& world, std::vector<RobotModel*> members, std::vector<ContactPair> pairs) {
  std::size_t largest = 0;
  bool all_newton_euler = true;
  std::vector<double> radii;
  for (RobotModel* model : members) {
    if (model == nullptr) throw std::invalid_argument("ContactIsland: null member");
    Member m;
    m.model = model;
    m.offset = n_;
    m.size = model->state_size();
    m.radius_m = model->params().body_radius;
    n_ += m.size;
    largest = std::max(largest, m.size);
    members_.push_back(m);
    radii.push_back(m.radius_m);
    all_newton_euler = all_newton_euler && model->kind() == ModelKind::newton_euler;
  }
  // Newton-Euler robots have their own contact code; bond-graph robots (and a mixed island, whose
  // bond-graph members need the engine to see the contact) run it as a bond graph.
  for (const ContactPair& p : pairs) {
    const bool bad_robot = p.robot >= members_.size() || (p.other_robot && (*p.other_robot <= p.robot ||
                                                                           *p.other_robot >= members_.size()));
    if (bad_robot || (!p.other_robot && p.element >= world_element_count(world))) {
      throw std::invalid_argument("ContactIsland: a pair names no member or element");
    }
  }
  if (all_newton_euler) {
    contact_ = make_newton_euler_contact(world, radii);
  } else {
    pairs_ = pairs;
    contact_ = make_bond_graph_contact(world, radii, std::move(pairs));
  }
  contact_offset_ = n_;
  n_ += contact_->state_size();
  member_jac_.resize(largest * largest);
  base_.resize(n_);
  perturbed_.resize(n_);
  x_work_.resize(n_);
  own_dot_.resize(n_ - contact_offset_);
  ports_.resize(members_.size());
  wrenches_.resize(members_.size());
}

ContactIsland::~ContactIsland() = default;

std::size_t ContactIsland::dissipated_index() const { return contact_offset_ + contact_->dissipated_index(); }

const CompiledBondGraph* ContactIsland::contact_bond_graph() const { return contact_->bond_graph(); }

bool ContactIsland::watches(std::span<const ContactPair> pairs) const {
  if (!contact_->bond_graph()) return true;
  return std::all_of(pairs.begin(), pairs.end(), [&](const ContactPair& p) {
    return std::find(pairs_.begin(), pairs_.end(), p) != pairs_.end();
  });
}

std::vector<BodyPort> ContactIsland::ports(std::span<const double> x) const {
  std::vector<BodyPort> out(members_.size());
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const BodyMotion b = members_[i].model->body_motion(x.subspan(members_[i].offset, members_[i].size));
    out[i] = {b.pose[0], b.pose[1], b.vX_m_s, b.vY_m_s, b.omega_rad_s, members_[i].radius_m};
  }
  return out;
}

std::vector<double> ContactIsland::join(const std::vector<std::span<const double>>& member_states,
                                        double dissipated_J) const {
  if (member_states.size() != members_.size()) throw std::invalid_argument("ContactIsland::join: wrong member count");
  std::vector<double> x;
  x.reserve(n_);
  for (std::size_t i = 0; i < members_.size(); ++i) {
    if (member_states[i].size() != members_[i].size) throw std::invalid_argument("ContactIsland::join: wrong state size");
    x.insert(x.end(), member_states[i].begin(), member_states[i].end());
  }
  x.resize(n_);
  const std::vector<BodyPort> bodies = ports(x);
  contact_->initial_state(bodies, dissipated_J, std::span<double>(x).subspan(contact_offset_));
  return x;
}

std::vector<std::string> ContactIsland::state_names() const {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const std::string prefix = "member" + std::to_string(i) + ".";
    for (const std::string& name : members_[i].model->state_names()) names.push_back(prefix + name);
  }
  for (const std::string& name : contact_->state_names()) names.push_back(name);
  return names;
}

double ContactIsland::atol_scale(std::size_t index) const {
  if (index >= contact_offset_) return contact_->atol_scale(index - contact_offset_);
  for (const Member& m : members_) {
    if (index < m.offset + m.size) return m.model->atol_scale(index - m.offset);
  }
  return 1.0;
}

void ContactIsland::rhs(double t, std::span<const double> x, std::span<double> xdot) {
  for (const Member& m : members_) m.model->rhs(t, x.subspan(m.offset, m.size), xdot.subspan(m.offset, m.size));
  std::fill(xdot.begin() + static_cast<std::ptrdiff_t>(contact_offset_), xdot.end(), 0.0);
  add_contacts(t, x, xdot);
}

bool ContactIsland::add_contacts(double t, std::span<const double> x, std::span<double> xdot) const {
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const BodyMotion b = members_[i].model->body_motion(x.subspan(members_[i].offset, members_[i].size));
    ports_[i] = {b.pose[0], b.pose[1], b.vX_m_s, b.vY_m_s, b.omega_rad_s, members_[i].radius_m};
  }
  const std::size_t own = n_ - contact_offset_;
  // The contact's own derivatives go to the workspace's tail, then add to xdot's.
  const std::span<double> own_dot(own_dot_);
  const bool any = contact_->forces(t, ports_, x.subspan(contact_offset_, own), own_dot, wrenches_);
  for (std::size_t k = 0; k < own; ++k) xdot[contact_offset_ + k] += own_dot[k];
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const BodyWrench& w = wrenches_[i];
    if (w.fX == 0 && w.fY == 0 && w.tau == 0) continue;
    const Member& m = members_[i];
    m.model->add_body_wrench(x.subspan(m.offset, m.size), xdot.subspan(m.offset, m.size), w.fX, w.fY, w.tau);
  }
  return any;
}

void ContactIsland::jacobian(double t, std::span<const double> x, std::span<double> jac) {
  std::fill(jac.begin(), jac.end(), 0.0);
  for (const Member& m : members_) {
    const std::span<double> block(member_jac_.data(), m.size * m.size);
    m.model->jacobian(t, x.subspan(m.offset, m.size), block);
    for (std::size_t c = 0; c < m.size; ++c) {
      for (std::size_t r = 0; r < m.size; ++r) jac[(m.offset + c) * n_ + m.offset + r] = block[c * m.size + r];
    }
  }
  // The contact's part, by forward differences over every state of each member that touches
  // something, and over the contact's own states.
  std::fill(base_.begin(), base_.end(), 0.0);
  if (!add_contacts(t, x, base_)) return;
  std::copy(x.begin(), x.end(), x_work_.begin());
  const std::vector<Touch> now = touches(x);
  std::vector<bool> touching(members_.size(), false);
  for (const Touch& touch : now) {
    touching[touch.robot] = true;
    if (touch.other_robot) touching[*touch.other_robot] = true;
  }
  const double root_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  auto column = [&](std::size_t k) {
    const double h = root_eps * std::max(std::abs(x[k]), 1e-3);
    x_work_[k] = x[k] + h;
    const double step = x_work_[k] - x[k];  // the increment as represented
    std::fill(perturbed_.begin(), perturbed_.end(), 0.0);
    add_contacts(t, x_work_, perturbed_);
    for (std::size_t r = 0; r < n_; ++r) jac[k * n_ + r] += (perturbed_[r] - base_[r]) / step;
    x_work_[k] = x[k];
  };
  for (std::size_t i = 0; i < members_.size(); ++i) {
    if (!touching[i]) continue;
    for (std::size_t k = members_[i].offset; k < members_[i].offset + members_[i].size; ++k) column(k);
  }
  for (std::size_t k : contact_->active_states(x.subspan(contact_offset_))) column(contact_offset_ + k);
}

EnergyState ContactIsland::contact_energy(std::span<const double> x) const {
  return contact_->energy(ports(x), x.subspan(contact_offset_));
}

std::vector<Touch> ContactIsland::touches(std::span<const double> x) const {
  return contact_->touches(ports(x), x.subspan(contact_offset_));
}

}  // namespace twomr::sim
