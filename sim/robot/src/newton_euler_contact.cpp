// The Newton-Euler model's contact: the law of docs/model.md "Contact between bodies" written out
// as forces, from the geometry at every evaluation, independently of the bond graph's elements
// (bond_graph_contact.cpp), so that the two models' agreement through collisions compares two
// implementations of it. Per touching pair, n the unit normal from the first body to the second
// (or from the body to the element), t = n turned +90 degrees, delta the overlap:
//   delta_dot = -(v_b - v_a).n                    (a fixed element has v_b = 0, omega_b = 0)
//   s_t       = (v_b - v_a).t - omega_b l_b - omega_a l_a,  l = r - delta/2 (the middle of the overlap)
//   F_n = max(0, k delta^n (1 + c delta_dot)),  F_t = mu F_n (2/pi) atan(k_t s_t)
//   on a: -F_n n + F_t t, torque l_a F_t;  on b: the opposite force, torque l_b F_t
// and the power the contact takes beyond its stored energy, (F_n - k delta^n) delta_dot + F_t s_t,
// is integrated into the one state of the contact.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "contact_model.hpp"

namespace twomr::sim {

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

namespace {

class NewtonEulerContact final : public ContactModel {
 public:
  NewtonEulerContact(const World& world, std::span<const double> radii_m)
      : world_(world), elements_(world_element_count(world)), bodies_(radii_m.size()) {}

  std::size_t state_size() const override { return 1; }
  std::vector<std::string> state_names() const override { return {"contact_dissipated_J"}; }
  double atol_scale(std::size_t) const override { return 1e3; }  // an energy integral, as the robots'
  std::size_t dissipated_index() const override { return 0; }

  void initial_state(std::span<const BodyPort>, double dissipated_J, std::span<double> own) const override {
    own[0] = dissipated_J;
  }

  bool forces(double, std::span<const BodyPort> bodies, std::span<const double>, std::span<double> own_dot,
              std::span<BodyWrench> wrenches) override {
    const ContactLaw& law = world_.contact;
    std::fill(wrenches.begin(), wrenches.end(), BodyWrench{});
    own_dot[0] = 0;
    bool any = false;
    for (std::size_t i = 0; i < bodies_; ++i) {
      const BodyPort& a = bodies[i];
      for (std::size_t j = i + 1; j < bodies_; ++j) {
        const BodyPort& b = bodies[j];
        const double dx = b.X - a.X, dy = b.Y - a.Y;
        const double d = std::hypot(dx, dy);
        const double overlap = a.radius + b.radius - d;
        if (!(overlap > 0)) continue;
        any = true;
        const double nx = d > 0 ? dx / d : 1.0, ny = d > 0 ? dy / d : 0.0;
        const double tx = -ny, ty = nx;
        const double la = a.radius - 0.5 * overlap, lb = b.radius - 0.5 * overlap;
        const double rel_vx = b.vX - a.vX, rel_vy = b.vY - a.vY;
        const double rate = -(rel_vx * nx + rel_vy * ny);
        const double slip = rel_vx * tx + rel_vy * ty - b.omega * lb - a.omega * la;
        const ContactForce f = contact_force(law, overlap, rate, slip);
        BodyWrench& wa = wrenches[i];
        BodyWrench& wb = wrenches[j];
        wa.fX += -f.normal_N * nx + f.tangential_N * tx;
        wa.fY += -f.normal_N * ny + f.tangential_N * ty;
        wa.tau += la * f.tangential_N;
        wb.fX += f.normal_N * nx - f.tangential_N * tx;
        wb.fY += f.normal_N * ny - f.tangential_N * ty;
        wb.tau += lb * f.tangential_N;
        own_dot[0] += f.dissipated_W;
      }
      for (std::size_t e = 0; e < elements_; ++e) {
        const WorldProximity p = world_proximity(world_, e, {a.X, a.Y});
        const double overlap = a.radius - p.distance_m;
        if (!(overlap > 0)) continue;
        any = true;
        const double nx = p.normal[0], ny = p.normal[1];
        const double tx = -ny, ty = nx;
        const double la = a.radius - 0.5 * overlap;
        const double rate = a.vX * nx + a.vY * ny;
        const double slip = -(a.vX * tx + a.vY * ty) - a.omega * la;
        const ContactForce f = contact_force(law, overlap, rate, slip);
        BodyWrench& wa = wrenches[i];
        wa.fX += -f.normal_N * nx + f.tangential_N * tx;
        wa.fY += -f.normal_N * ny + f.tangential_N * ty;
        wa.tau += la * f.tangential_N;
        own_dot[0] += f.dissipated_W;
      }
    }
    return any;
  }

  EnergyState energy(std::span<const BodyPort> bodies, std::span<const double> own) const override {
    EnergyState e;
    for (const Touch& touch : touches(bodies, own)) e.stored_J += contact_stored_energy_J(world_.contact, touch.overlap_m);
    e.dissipated_J = own[0];  // supplied_J stays 0: this law keeps no integral of the bodies' work
    return e;
  }

  // The forces follow from the geometry alone.
  std::vector<std::size_t> active_states(std::span<const double>) const override { return {}; }

  std::vector<Touch> touches(std::span<const BodyPort> bodies, std::span<const double>) const override {
    std::vector<Touch> out;
    for (std::size_t i = 0; i < bodies_; ++i) {
      const BodyPort& a = bodies[i];
      for (std::size_t j = i + 1; j < bodies_; ++j) {
        const double overlap = a.radius + bodies[j].radius - std::hypot(bodies[j].X - a.X, bodies[j].Y - a.Y);
        if (overlap > 0) out.push_back({i, j, 0, overlap});
      }
      for (std::size_t e = 0; e < elements_; ++e) {
        const double overlap = a.radius - world_proximity(world_, e, {a.X, a.Y}).distance_m;
        if (overlap > 0) out.push_back({i, std::nullopt, e, overlap});
      }
    }
    return out;
  }

 private:
  const World& world_;
  std::size_t elements_;
  std::size_t bodies_;
};

}  // namespace

std::unique_ptr<ContactModel> make_newton_euler_contact(const World& world, std::span<const double> radii_m) {
  return std::make_unique<NewtonEulerContact>(world, radii_m);
}

}  // namespace twomr::sim
