// The bond-graph robots' contact: the law of docs/model.md "Contact between bodies" as bond-graph
// elements, compiled by the engine once per island, so that the engine's energy audit (the C's
// stored energy, the R's dissipation, the power the bodies supply) covers it.
//
// The graph's boundary is the bodies' ports: per member i, flow sources MSf:vX.i, MSf:vY.i, MSf:w.i
// (inputs: the centre's world velocity and the yaw rate) on 1-junctions 1_vX.i, 1_vY.i, 1_w.i. The
// effort on a source's bond is the force (torque) the contact takes from that body, so the body
// gets minus it through add_body_wrench. Per pair p the island watches, of bodies a, b (or a body
// and a world element, which has no velocity):
//
//   normal      MTF n_x, n_y from 1_vX.a, 1_vY.a (and -n_x, -n_y from b) into 0_n.p, whose summed
//               flow is the approach rate delta_dot = (v_a - v_b).n; it drives 1_n.p, which carries
//               C:delta.p (one_sided_power: k max(delta, 0)^n, its state the overlap) and
//               R:hc.p (hunt_crossley(c) modulated by the C's effort k delta^n): the effort at
//               1_n.p is F_n = k delta^n (1 + max(-1, c delta_dot)) = max(0, k delta^n (1 + c delta_dot)).
//   tangential  MTF -t_x, -t_y, -l_a from a's junctions and t_x, t_y, -l_b from b's into 0_t.p,
//               whose flow is the slip s_t = (v_b - v_a).t - omega_b l_b - omega_a l_a; it drives
//               R:fr.p, atan(mu, k_t) modulated by F_n (the effort of bond b_n.p).
//
// n (from a to b) and t = n turned +90 degrees are the geometry's, set as inputs n_x.p, n_y.p
// from the bodies' positions at every evaluation: the MTFs are modulated by them. The lever arms
// l = r - delta/2 (to the middle of the overlap) are signals of the C's state. The C's state is
// integrated from delta_dot and starts from the geometry when the island forms, so it is the
// overlap, negative while the bodies are apart (the C then pushes with nothing, and both R's,
// modulated by zero, take nothing).
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "contact_model.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

std::string body(const char* what, std::size_t i) { return std::string(what) + "." + std::to_string(i); }
std::string pair_name(const char* what, std::size_t p) { return std::string(what) + ".p" + std::to_string(p); }

BondGraph assemble(const World& world, std::span<const double> radii_m, const std::vector<ContactPair>& pairs) {
  const ContactLaw& law = world.contact;
  BondGraph g("contact");
  for (std::size_t i = 0; i < radii_m.size(); ++i) {
    for (const char* v : {"vX", "vY", "w"}) {
      const std::string source = body(v, i), junction = "1_" + source;
      g.add_input(source);
      g.msf(source, Signal::input(source)).one(junction).bond("b_" + source, source, junction);
    }
  }
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const std::string nx = pair_name("n_x", p), ny = pair_name("n_y", p);
    g.add_input(nx).add_input(ny);
    const std::string normal = pair_name("0_n", p), approach = pair_name("1_n", p), tangent = pair_name("0_t", p);
    const std::string delta = pair_name("delta", p), hc = pair_name("hc", p), fr = pair_name("fr", p);
    g.zero(normal).one(approach).bond(pair_name("b_n", p), normal, approach);
    g.c(delta, CapacitorLaw::one_sided_power(law.stiffness, law.exponent)).bond("b_" + delta, approach, delta);
    g.r(hc, ResistorLaw::hunt_crossley(law.damping_s_m).modulated_by(Signal::effort("b_" + delta)))
        .bond("b_" + hc, approach, hc);
    g.zero(tangent);
    g.r(fr, ResistorLaw::atan(law.friction, law.k_slip_s_m).modulated_by(Signal::effort(pair_name("b_n", p))))
        .bond("b_" + fr, tangent, fr);
    // An MTF from a body's junction into a pair's junction.
    auto couple = [&](const std::string& name, const std::string& from, const std::string& to, Signal modulus) {
      g.mtf(name, modulus).bond("b_" + name + "_in", from, name).bond("b_" + name + "_out", name, to);
    };
    auto lever = [&](std::size_t i) {
      // -(r - delta/2)
      Signal s = Signal::state(delta, Signal::Function::linear, 0.5);
      s.offset = -radii_m[i];
      return s;
    };
    const std::size_t a = pairs[p].robot;
    couple(pair_name("na_x", p), "1_" + body("vX", a), normal, Signal::input(nx, 1.0));
    couple(pair_name("na_y", p), "1_" + body("vY", a), normal, Signal::input(ny, 1.0));
    couple(pair_name("ta_x", p), "1_" + body("vX", a), tangent, Signal::input(ny, 1.0));   // -t_x = n_y
    couple(pair_name("ta_y", p), "1_" + body("vY", a), tangent, Signal::input(nx, -1.0));  // -t_y = -n_x
    couple(pair_name("ta_w", p), "1_" + body("w", a), tangent, lever(a));
    if (pairs[p].other_robot) {
      const std::size_t b = *pairs[p].other_robot;
      couple(pair_name("nb_x", p), "1_" + body("vX", b), normal, Signal::input(nx, -1.0));
      couple(pair_name("nb_y", p), "1_" + body("vY", b), normal, Signal::input(ny, -1.0));
      couple(pair_name("tb_x", p), "1_" + body("vX", b), tangent, Signal::input(ny, -1.0));  // t_x = -n_y
      couple(pair_name("tb_y", p), "1_" + body("vY", b), tangent, Signal::input(nx, 1.0));   // t_y = n_x
      couple(pair_name("tb_w", p), "1_" + body("w", b), tangent, lever(b));
    }
  }
  return g;
}

class BondGraphContact final : public ContactModel {
 public:
  BondGraphContact(const World& world, std::span<const double> radii_m, std::vector<ContactPair> pairs)
      : world_(world), radii_(radii_m.begin(), radii_m.end()), pairs_(std::move(pairs)) {
    graph_ = std::make_unique<CompiledBondGraph>(assemble(world, radii_, pairs_));
    const std::size_t n = radii_.size();
    inputs_.assign(3 * n + 2 * pairs_.size(), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t c = 0; c < 3; ++c) {
        source_bond_.push_back(graph_->bond_index("b_" + body(c == 0 ? "vX" : c == 1 ? "vY" : "w", i)));
      }
    }
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      delta_state_.push_back(graph_->state_index(pair_name("delta", p)));
      delta_bond_.push_back(graph_->bond_index("b_" + pair_name("delta", p)));
    }
    supplied_ = *graph_->supplied_energy_index();
    dissipated_ = *graph_->dissipated_energy_index();
  }

  std::size_t state_size() const override { return graph_->state_size(); }
  std::vector<std::string> state_names() const override {
    std::vector<std::string> names = graph_->state_names();
    for (std::string& name : names) name = "contact." + name;
    return names;
  }
  double atol_scale(std::size_t index) const override { return graph_->atol_scale(index); }
  std::size_t dissipated_index() const override { return dissipated_; }

  void initial_state(std::span<const BodyPort> bodies, double dissipated_J, std::span<double> own) const override {
    const std::vector<double> x0 = graph_->initial_state();
    std::copy(x0.begin(), x0.end(), own.begin());
    for (std::size_t p = 0; p < pairs_.size(); ++p) own[delta_state_[p]] = geometry(bodies, p).overlap;
    own[dissipated_] = dissipated_J;
  }

  bool forces(double t, std::span<const BodyPort> bodies, std::span<const double> own, std::span<double> own_dot,
              std::span<BodyWrench> wrenches) override {
    const std::size_t n = radii_.size();
    for (std::size_t i = 0; i < n; ++i) {
      inputs_[3 * i] = bodies[i].vX;
      inputs_[3 * i + 1] = bodies[i].vY;
      inputs_[3 * i + 2] = bodies[i].omega;
    }
    bool any = false;
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const Geometry g = geometry(bodies, p);
      inputs_[3 * n + 2 * p] = g.nx;
      inputs_[3 * n + 2 * p + 1] = g.ny;
      any = any || own[delta_state_[p]] > 0;
    }
    graph_->set_inputs(inputs_);
    graph_->evaluate(t, own);
    std::fill(own_dot.begin(), own_dot.end(), 0.0);
    for (std::size_t p = 0; p < pairs_.size(); ++p) own_dot[delta_state_[p]] = graph_->flow(delta_bond_[p]);
    own_dot[supplied_] = graph_->supplied_power();
    own_dot[dissipated_] = graph_->dissipated_power();
    for (std::size_t i = 0; i < n; ++i) {
      wrenches[i] = {-graph_->effort(source_bond_[3 * i]), -graph_->effort(source_bond_[3 * i + 1]),
                     -graph_->effort(source_bond_[3 * i + 2])};
    }
    return any;
  }

  EnergyState energy(std::span<const BodyPort>, std::span<const double> own) const override {
    return {graph_->stored_energy(own), own[supplied_], own[dissipated_]};
  }

  std::vector<Touch> touches(std::span<const BodyPort>, std::span<const double> own) const override {
    std::vector<Touch> out;
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      const double overlap = own[delta_state_[p]];
      if (overlap > 0) out.push_back({pairs_[p].robot, pairs_[p].other_robot, pairs_[p].element, overlap});
    }
    return out;
  }

  // An overlap acts only while it is positive (the spring, both resistors and the lever arms).
  std::vector<std::size_t> active_states(std::span<const double> own) const override {
    std::vector<std::size_t> out;
    for (std::size_t p = 0; p < pairs_.size(); ++p) {
      if (own[delta_state_[p]] > 0) out.push_back(delta_state_[p]);
    }
    return out;
  }

  const CompiledBondGraph* bond_graph() const override { return graph_.get(); }

 private:
  struct Geometry {
    double nx = 1, ny = 0;  // unit normal from a towards b (or the element)
    double overlap = 0;     // r_a + r_b - distance (m); negative apart
  };
  Geometry geometry(std::span<const BodyPort> bodies, std::size_t p) const {
    const BodyPort& a = bodies[pairs_[p].robot];
    Geometry g;
    if (pairs_[p].other_robot) {
      const BodyPort& b = bodies[*pairs_[p].other_robot];
      const double dx = b.X - a.X, dy = b.Y - a.Y, d = std::hypot(dx, dy);
      if (d > 0) g = {dx / d, dy / d, 0};
      g.overlap = a.radius + b.radius - d;
    } else {
      const WorldProximity w = world_proximity(world_, pairs_[p].element, {a.X, a.Y});
      g = {w.normal[0], w.normal[1], a.radius - w.distance_m};
    }
    return g;
  }

  const World& world_;
  std::vector<double> radii_;
  std::vector<ContactPair> pairs_;
  std::unique_ptr<CompiledBondGraph> graph_;
  std::vector<double> inputs_;  // vX, vY, w per member, then n_x, n_y per pair
  std::vector<std::size_t> source_bond_, delta_state_, delta_bond_;
  std::size_t supplied_ = 0, dissipated_ = 0;
};

}  // namespace

std::unique_ptr<ContactModel> make_bond_graph_contact(const World& world, std::span<const double> radii_m,
                                                      std::vector<ContactPair> pairs) {
  return std::make_unique<BondGraphContact>(world, radii_m, std::move(pairs));
}

}  // namespace twomr::sim
