// The contact law and the contact island (twomr/robot/contact.hpp).
#include "twomr/robot/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace twomr::sim {
namespace {

// The state of one body at its port.
struct Port {
  double X, Y, vX, vY, omega;
};

}  // namespace

ContactForce contact_force(const ContactLaw& law, double overlap_m, double overlap_rate_m_s, double slip_m_s) {
  ContactForce f;
  if (!(overlap_m > 0)) return f;
  const double spring_N = law.stiffness * std::pow(overlap_m, law.exponent);
  f.normal_N = std::max(0.0, spring_N * (1 + law.damping_s_m * overlap_rate_m_s));
  f.tangential_N = law.friction * f.normal_N * (2 / std::numbers::pi) * std::atan(law.k_slip_s_m * slip_m_s);
  f.dissipated_W = (f.normal_N - spring_N) * overlap_rate_m_s + f.tangential_N * slip_m_s;
  return f;
}

double contact_stored_energy_J(const ContactLaw& law, double overlap_m) {
  if (!(overlap_m > 0)) return 0;
  return law.stiffness * std::pow(overlap_m, law.exponent + 1) / (law.exponent + 1);
}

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

ContactIsland::ContactIsland(const World& world, std::vector<RobotModel*> members) : world_(world) {
  std::size_t largest = 0;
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
  }
  n_ += 1;  // the contact's dissipated energy
  elements_ = world_element_count(world_);
  member_jac_.resize(largest * largest);
  base_.resize(n_);
  perturbed_.resize(n_);
  x_work_.resize(n_);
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
  x.push_back(dissipated_J);
  return x;
}

std::vector<std::string> ContactIsland::state_names() const {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const std::string prefix = "member" + std::to_string(i) + ".";
    for (const std::string& name : members_[i].model->state_names()) names.push_back(prefix + name);
  }
  names.push_back("contact_dissipated_J");
  return names;
}

double ContactIsland::atol_scale(std::size_t index) const {
  if (index == n_ - 1) return 1e3;  // an energy integral, like the robots' own
  for (const Member& m : members_) {
    if (index < m.offset + m.size) return m.model->atol_scale(index - m.offset);
  }
  return 1.0;
}

void ContactIsland::rhs(double t, std::span<const double> x, std::span<double> xdot) {
  for (const Member& m : members_) m.model->rhs(t, x.subspan(m.offset, m.size), xdot.subspan(m.offset, m.size));
  xdot[n_ - 1] = 0;
  add_contacts(x, xdot);
}

bool ContactIsland::add_contacts(std::span<const double> x, std::span<double> xdot) const {
  const ContactLaw& law = world_.contact;
  bool any = false;
  // Ports first: each body's pose and velocity, read once.
  auto port = [&](std::size_t i) {
    const BodyMotion b = members_[i].model->body_motion(x.subspan(members_[i].offset, members_[i].size));
    return Port{b.pose[0], b.pose[1], b.vX_m_s, b.vY_m_s, b.omega_rad_s};
  };
  auto push = [&](std::size_t i, double fX, double fY, double tau) {
    const Member& m = members_[i];
    m.model->add_body_wrench(x.subspan(m.offset, m.size), xdot.subspan(m.offset, m.size), fX, fY, tau);
  };
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const Port a = port(i);
    const double ra = members_[i].radius_m;
    for (std::size_t j = i + 1; j < members_.size(); ++j) {
      const double rb = members_[j].radius_m;
      const BodyMotion bm = members_[j].model->body_motion(x.subspan(members_[j].offset, members_[j].size));
      const double dx = bm.pose[0] - a.X, dy = bm.pose[1] - a.Y;
      const double d = std::hypot(dx, dy);
      const double overlap = ra + rb - d;
      if (!(overlap > 0)) continue;
      any = true;
      // n from a to b, t = n rotated +90 degrees; the lever arms reach the middle of the overlap.
      const double nx = d > 0 ? dx / d : 1.0, ny = d > 0 ? dy / d : 0.0;
      const double tx = -ny, ty = nx;
      const double la = ra - 0.5 * overlap, lb = rb - 0.5 * overlap;
      const double rel_vx = bm.vX_m_s - a.vX, rel_vy = bm.vY_m_s - a.vY;
      const double rate = -(rel_vx * nx + rel_vy * ny);
      const double slip = rel_vx * tx + rel_vy * ty - bm.omega_rad_s * lb - a.omega * la;
      const ContactForce f = contact_force(law, overlap, rate, slip);
      // On a: -F_n n + F_t t, torque la F_t; on b the opposite force, torque lb F_t.
      push(i, -f.normal_N * nx + f.tangential_N * tx, -f.normal_N * ny + f.tangential_N * ty, la * f.tangential_N);
      push(j, f.normal_N * nx - f.tangential_N * tx, f.normal_N * ny - f.tangential_N * ty, lb * f.tangential_N);
      xdot[n_ - 1] += f.dissipated_W;
    }
    for (std::size_t e = 0; e < elements_; ++e) {
      const WorldProximity p = world_proximity(world_, e, {a.X, a.Y});
      const double overlap = ra - p.distance_m;
      if (!(overlap > 0)) continue;
      any = true;
      const double nx = p.normal[0], ny = p.normal[1];
      const double tx = -ny, ty = nx;
      const double la = ra - 0.5 * overlap;
      // The element is fixed: the relative velocity is minus the body's.
      const double rate = a.vX * nx + a.vY * ny;
      const double slip = -(a.vX * tx + a.vY * ty) - a.omega * la;
      const ContactForce f = contact_force(law, overlap, rate, slip);
      push(i, -f.normal_N * nx + f.tangential_N * tx, -f.normal_N * ny + f.tangential_N * ty, la * f.tangential_N);
      xdot[n_ - 1] += f.dissipated_W;
    }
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
  // The contact's part, by forward differences over every state of each member that touches something.
  std::fill(base_.begin(), base_.end(), 0.0);
  if (!add_contacts(x, base_)) return;
  std::copy(x.begin(), x.end(), x_work_.begin());
  const std::vector<Touch> now = touches(x);
  std::vector<bool> touching(members_.size(), false);
  for (const Touch& touch : now) {
    touching[touch.robot] = true;
    if (touch.other_robot) touching[*touch.other_robot] = true;
  }
  const double root_eps = std::sqrt(std::numeric_limits<double>::epsilon());
  for (std::size_t i = 0; i < members_.size(); ++i) {
    if (!touching[i]) continue;
    const Member& m = members_[i];
    for (std::size_t k = m.offset; k < m.offset + m.size; ++k) {
      const double h = root_eps * std::max(std::abs(x[k]), 1e-3);
      x_work_[k] = x[k] + h;
      const double step = x_work_[k] - x[k];  // the increment as represented
      std::fill(perturbed_.begin(), perturbed_.end(), 0.0);
      add_contacts(x_work_, perturbed_);
      for (std::size_t r = 0; r < n_; ++r) jac[k * n_ + r] += (perturbed_[r] - base_[r]) / step;
      x_work_[k] = x[k];
    }
  }
}

double ContactIsland::stored_energy_J(std::span<const double> x) const {
  double total = 0;
  for (const Touch& touch : touches(x)) total += contact_stored_energy_J(world_.contact, touch.overlap_m);
  return total;
}

std::vector<Touch> ContactIsland::touches(std::span<const double> x) const {
  std::vector<Touch> out;
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const BodyMotion a = members_[i].model->body_motion(x.subspan(members_[i].offset, members_[i].size));
    for (std::size_t j = i + 1; j < members_.size(); ++j) {
      const BodyMotion b = members_[j].model->body_motion(x.subspan(members_[j].offset, members_[j].size));
      const double overlap = members_[i].radius_m + members_[j].radius_m -
                             std::hypot(b.pose[0] - a.pose[0], b.pose[1] - a.pose[1]);
      if (overlap > 0) out.push_back({i, j, 0, overlap});
    }
    for (std::size_t e = 0; e < elements_; ++e) {
      const double overlap = members_[i].radius_m - world_proximity(world_, e, {a.pose[0], a.pose[1]}).distance_m;
      if (overlap > 0) out.push_back({i, std::nullopt, e, overlap});
    }
  }
  return out;
}

}  // namespace twomr::sim
