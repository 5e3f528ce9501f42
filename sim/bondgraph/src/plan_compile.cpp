// Compilation of a causal bond graph into a plan: the graph's variables as slots, the states, one
// operation per element law, then scheduling, folding, hoisting and lowering (plan.hpp).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::uint32_t a, std::uint32_t b) { parent[find(a)] = find(b); }
};

// The plan's law for a nonlinear (not linear) resistor law.
Law plan_law(const ResistorLaw& l) {
  switch (l.kind) {
    case ResistorLaw::Kind::atan: return Law{LawKind::atan, l.saturation, l.sharpness, nullptr};
    case ResistorLaw::Kind::tanh: return Law{LawKind::tanh, l.saturation, l.sharpness, nullptr};
    case ResistorLaw::Kind::custom: return Law{LawKind::custom, 0, 0, detail::find_resistor_law(l.custom_name)};
    case ResistorLaw::Kind::hunt_crossley: return Law{LawKind::hunt_crossley, 1.0, l.damping, nullptr};
    case ResistorLaw::Kind::linear: break;
  }
  throw std::logic_error("plan_law: a linear law is a scaling");
}

Operation simple(Code code, std::uint32_t out, std::uint32_t a, double c) {
  Operation op;
  op.code = code;
  op.out = out;
  op.a = a;
  op.c = c;
  return op;
}

// The steps of Plan::compile before scheduling, and what they share.
class PlanBuilder {
 public:
  explicit PlanBuilder(CompiledBondGraph::Plan& plan)
      : p_(plan), elements_(plan.graph.elements()), bonds_(plan.graph.bonds()) {}

  // Variables: effort of bond b is b, flow is B + b. Junctions make some of them one slot: the
  // efforts at a 0-junction, the flows at a 1-junction.
  void assign_slots() {
    const std::size_t B = bonds_.size();
    UnionFind uf(2 * B);
    for (std::size_t k = 0; k < elements_.size(); ++k) {
      const ElementKind kind = elements_[k].kind;
      if (kind != ElementKind::Zero && kind != ElementKind::One) continue;
      const auto& attached = p_.graph.bonds_of(k);
      const std::uint32_t offset = kind == ElementKind::Zero ? 0 : static_cast<std::uint32_t>(B);
      for (std::size_t n = 1; n < attached.size(); ++n) {
        uf.unite(offset + static_cast<std::uint32_t>(attached[n]), offset + static_cast<std::uint32_t>(attached[0]));
      }
    }
    std::vector<std::uint32_t> slot_of_root(2 * B, UINT32_MAX);
    p_.slot_count = 0;
    auto slot = [&](std::uint32_t variable) {
      const std::uint32_t root = uf.find(variable);
      if (slot_of_root[root] == UINT32_MAX) slot_of_root[root] = static_cast<std::uint32_t>(p_.slot_count++);
      return slot_of_root[root];
    };
    p_.effort_slot.resize(B);
    p_.flow_slot.resize(B);
    for (std::size_t b = 0; b < B; ++b) {
      p_.effort_slot[b] = slot(static_cast<std::uint32_t>(b));
      p_.flow_slot[b] = slot(static_cast<std::uint32_t>(B + b));
    }
  }

  // States, in element order, then (tracking energy) the supplied and dissipated energies.
  void number_states() {
    state_of_element_.assign(elements_.size(), -1);
    for (std::size_t k = 0; k < elements_.size(); ++k) {
      const ElementKind kind = elements_[k].kind;
      if (role(k) == DaeRole::derivative_storage) continue;
      if (kind == ElementKind::I || kind == ElementKind::C || kind == ElementKind::FI) {
        state_of_element_[k] = static_cast<std::int64_t>(p_.state_names.size());
        p_.state_names.push_back(elements_[k].name);
        p_.state_element.push_back(k);
        const bool nonlinear = kind == ElementKind::C && !elements_[k].capacitor_law.is_linear();
        p_.stored_energy_weight.push_back(kind == ElementKind::FI || nonlinear ? 0.0 : 0.5 / elements_[k].value);
        if (nonlinear) {
          const CapacitorLaw& law = elements_[k].capacitor_law;
          p_.nonlinear_energy.push_back(
              {static_cast<std::uint32_t>(state_of_element_[k]), law.stiffness, law.exponent});
        }
      }
    }
    p_.dynamic_states = p_.state_names.size();
    if (p_.options.track_energy) {
      p_.supplied_index = p_.state_names.size();
      p_.state_names.push_back("energy.supplied");
      p_.dissipated_index = p_.state_names.size();
      p_.state_names.push_back("energy.dissipated");
    }
    p_.input_count = p_.graph.inputs().size();
    // The DAE path's algebraic variables follow the states, in element order.
    algebraic_of_element_.assign(elements_.size(), -1);
    for (std::size_t k = 0; k < elements_.size(); ++k) {
      if (role(k) == DaeRole::none) continue;
      algebraic_of_element_[k] = static_cast<std::int64_t>(p_.algebraic.size());
      Algebraic a{};
      a.element = k;
      a.derivative = role(k) == DaeRole::derivative_storage;
      a.index = static_cast<std::uint32_t>(p_.state_names.size() + p_.algebraic.size());
      p_.algebraic.push_back(a);
    }
  }

  // The operations of every element's law, in element order, with the derivatives, power terms
  // and laws they bring.
  std::vector<PendingOp> emit_operations() {
    for (std::size_t k = 0; k < elements_.size(); ++k) {
      switch (elements_[k].kind) {
        case ElementKind::Se:
        case ElementKind::MSe:
        case ElementKind::Sf:
        case ElementKind::MSf: emit_source(k); break;
        case ElementKind::I:
        case ElementKind::C:
        case ElementKind::FI: emit_storage(k); break;
        case ElementKind::R: emit_resistor(k); break;
        case ElementKind::TF:
        case ElementKind::MTF:
        case ElementKind::GY:
        case ElementKind::MGY: emit_two_port(k); break;
        case ElementKind::Zero:
        case ElementKind::One: emit_junction(k); break;
      }
    }
    return std::move(pending_);
  }

 private:
  void emit(std::size_t element, Operation op, std::vector<std::uint32_t> reads, std::vector<Term> t = {}) {
    pending_.push_back(PendingOp{op, std::move(t), std::move(reads), element});
  }
  bool is_to(std::size_t b, std::size_t k) const { return bonds_[b].to == elements_[k].name; }
  DaeRole role(std::size_t k) const { return p_.dae_role.empty() ? DaeRole::none : p_.dae_role[k]; }
  // k computes the effort of bond b under the assigned causality.
  bool sets_effort(std::size_t b, std::size_t k) const { return (p_.causality[b] == EffortSetter::to) == is_to(b, k); }
  double sign(std::size_t b, std::size_t k) const { return is_to(b, k) ? 1.0 : -1.0; }

  void emit_signal(std::size_t k, const Signal& s, std::uint32_t out) {
    Operation op;
    op.code = Code::signal;
    op.out = out;
    op.c = s.gain;
    op.offset = s.offset;
    op.function = s.function;
    std::vector<std::uint32_t> reads;
    switch (s.source) {
      case Signal::Source::time: op.source = Source::time; break;
      case Signal::Source::input: {
        op.source = Source::input;
        const auto& names = p_.graph.inputs();
        op.a = static_cast<std::uint32_t>(std::find(names.begin(), names.end(), s.name) - names.begin());
        break;
      }
      case Signal::Source::state:
        op.source = Source::state;
        op.a = static_cast<std::uint32_t>(state_of_element_[*p_.graph.element_index(s.name)]);
        break;
      case Signal::Source::effort:
      case Signal::Source::flow: {
        op.source = Source::slot;
        const std::size_t b = *p_.graph.bond_index(s.name);
        op.a = s.source == Signal::Source::effort ? p_.effort_slot[b] : p_.flow_slot[b];
        reads.push_back(op.a);
        break;
      }
    }
    emit(k, op, reads);
  }

  void emit_source(std::size_t k) {
    const Element& e = elements_[k];
    const std::size_t b = p_.graph.bonds_of(k)[0];
    const bool effort = e.kind == ElementKind::Se || e.kind == ElementKind::MSe;
    const std::uint32_t out = effort ? p_.effort_slot[b] : p_.flow_slot[b];
    if (e.kind == ElementKind::Se || e.kind == ElementKind::Sf) {
      emit(k, simple(Code::constant, out, 0, e.value), {});
    } else {
      emit_signal(k, e.signal, out);
    }
    // The power a source delivers is the power into it, negated. An eliminated element's
    // stand-in delivers none: its true effort (flow) is inertial (stored), never supplied.
    if (!p_.null_source.empty() && p_.null_source[k]) return;
    p_.supplied.push_back({p_.effort_slot[b], p_.flow_slot[b], -sign(b, k)});
  }

  void emit_storage(std::size_t k) {
    const Element& e = elements_[k];
    const std::size_t b = p_.graph.bonds_of(k)[0];
    if (role(k) == DaeRole::derivative_storage) {
      // Its effort (I) or flow (C) is an algebraic variable; the plan computes the other one.
      Algebraic& a = p_.algebraic[static_cast<std::size_t>(algebraic_of_element_[k])];
      const bool inertia = e.kind == ElementKind::I;
      a.read_slot = inertia ? p_.effort_slot[b] : p_.flow_slot[b];
      a.residual_slot = inertia ? p_.flow_slot[b] : p_.effort_slot[b];
      a.gain = sign(b, k) * e.value;
      emit(k, simple(Code::state, a.read_slot, a.index, 1.0), {});
      return;
    }
    const auto state = static_cast<std::uint32_t>(state_of_element_[k]);
    const double s = sign(b, k);
    if (e.kind == ElementKind::I) {
      emit(k, simple(Code::state, p_.flow_slot[b], state, 1.0 / e.value), {});
      p_.derivatives.push_back({state, p_.effort_slot[b], s});
    } else if (e.kind == ElementKind::C && !e.capacitor_law.is_linear()) {
      // The displacement into a slot of its own, then the law on it.
      const auto q = static_cast<std::uint32_t>(p_.slot_count++);
      emit(k, simple(Code::state, q, state, 1.0), {});
      Operation op = simple(Code::law, p_.effort_slot[b], q, 1.0);
      op.m = static_cast<std::uint32_t>(p_.laws.size());
      p_.laws.push_back(Law{LawKind::one_sided_power, e.capacitor_law.stiffness, e.capacitor_law.exponent, nullptr});
      emit(k, op, {q});
      p_.derivatives.push_back({state, p_.flow_slot[b], s});
    } else if (e.kind == ElementKind::C) {
      emit(k, simple(Code::state, p_.effort_slot[b], state, 1.0 / e.value), {});
      p_.derivatives.push_back({state, p_.flow_slot[b], s});
    } else {
      emit(k, simple(Code::constant, p_.effort_slot[b], 0, 0.0), {});
      p_.derivatives.push_back({state, p_.flow_slot[b], s});
    }
  }

  // e = phi(s * f) into `out` from the flow in slot `flow`: a scaling for a linear law, a law
  // operation otherwise; with a modulation, phi into a slot of its own, times the signal's value.
  void emit_law(std::size_t k, std::uint32_t out, std::uint32_t flow, double s) {
    const ResistorLaw& law = elements_[k].law;
    const std::uint32_t phi = law.modulation ? static_cast<std::uint32_t>(p_.slot_count++) : out;
    if (law.kind == ResistorLaw::Kind::linear) {
      emit(k, simple(Code::scale, phi, flow, s * law.resistance), {flow});
    } else {
      Operation op = simple(Code::law, phi, flow, s);
      op.m = static_cast<std::uint32_t>(p_.laws.size());
      p_.laws.push_back(plan_law(law));
      emit(k, op, {flow});
    }
    if (!law.modulation) return;
    const auto m = static_cast<std::uint32_t>(p_.slot_count++);
    emit_signal(k, *law.modulation, m);
    Operation op = simple(Code::mul, out, phi, 1.0);
    op.m = m;
    emit(k, op, {phi, m});
  }

  void emit_resistor(std::size_t k) {
    const Element& e = elements_[k];
    const std::size_t b = p_.graph.bonds_of(k)[0];
    const double s = sign(b, k);
    const std::uint32_t effort = p_.effort_slot[b], flow = p_.flow_slot[b];
    p_.dissipated.push_back({effort, flow, s});
    if (role(k) == DaeRole::torn_resistor) {
      // A resistor that tears a loop: its law reads its flow from an algebraic variable, and the
      // residual compares that with the flow the rest of the graph gives its bond.
      Algebraic& a = p_.algebraic[static_cast<std::size_t>(algebraic_of_element_[k])];
      a.read_slot = static_cast<std::uint32_t>(p_.slot_count++);
      a.residual_slot = flow;
      a.gain = 1.0;
      emit(k, simple(Code::state, a.read_slot, a.index, 1.0), {});
      emit_law(k, effort, a.read_slot, s);
      return;
    }
    if (sets_effort(b, k)) {
      emit_law(k, effort, flow, s);
    } else {
      if (e.law.resistance == 0) {
        throw CausalityError(CausalityError::Kind::conflict, {e.name}, "",
                             "resistor '" + e.name + "' has zero resistance but is in effort-in causality "
                             "(its flow would be effort/0)");
      }
      emit(k, simple(Code::scale, flow, effort, s / e.law.resistance), {effort});
    }
  }

  // The slot of a modulated two-port's modulus, and the gain left to apply in its multiplication.
  // The gain of a modulus without offset is applied in the multiplication, so that moduli that
  // differ only by gain (cos(theta) and -cos(theta) in a rotation) share one evaluation of the
  // function.
  std::pair<std::uint32_t, double> modulus(std::size_t k) {
    Signal base = elements_[k].signal;
    double gain = 1.0;
    if (base.offset == 0 && base.gain != 0) {
      gain = base.gain;
      base.gain = 1.0;
    }
    const auto key = std::make_tuple(static_cast<int>(base.source), base.name, static_cast<int>(base.function),
                                     base.gain, base.offset);
    auto cached = modulus_slots_.find(key);
    if (cached != modulus_slots_.end()) return {cached->second, gain};
    const auto mod = static_cast<std::uint32_t>(p_.slot_count++);
    modulus_slots_.emplace(key, mod);
    emit_signal(k, base, mod);
    return {mod, gain};
  }

  void emit_two_port(std::size_t k) {
    const Element& e = elements_[k];
    const auto& attached = p_.graph.bonds_of(k);
    const std::size_t in = is_to(attached[0], k) ? attached[0] : attached[1];
    const std::size_t out = in == attached[0] ? attached[1] : attached[0];
    const bool modulated = e.kind == ElementKind::MTF || e.kind == ElementKind::MGY;
    std::uint32_t mod = 0;
    double gain = 1.0;
    if (modulated) std::tie(mod, gain) = modulus(k);
    // y = n*x, or y = x/n, with n constant or from the modulus slot.
    auto times = [&](std::uint32_t y, std::uint32_t x) {
      if (!modulated) {
        emit(k, simple(Code::scale, y, x, e.value), {x});
      } else {
        Operation op = simple(Code::mul, y, x, gain);
        op.m = mod;
        emit(k, op, {x, mod});
      }
    };
    auto divided = [&](std::uint32_t y, std::uint32_t x) {
      if (!modulated) {
        emit(k, simple(Code::scale, y, x, 1.0 / e.value), {x});
      } else {
        Operation op = simple(Code::div, y, x, 1.0 / gain);
        op.m = mod;
        emit(k, op, {x, mod});
      }
    };
    const auto& effort = p_.effort_slot;
    const auto& flow = p_.flow_slot;
    if (e.kind == ElementKind::TF || e.kind == ElementKind::MTF) {
      // e_in = n e_out, f_out = n f_in
      if (sets_effort(out, k)) {
        divided(effort[out], effort[in]);
        divided(flow[in], flow[out]);
      } else {
        times(effort[in], effort[out]);
        times(flow[out], flow[in]);
      }
    } else {
      // e_in = r f_out, e_out = r f_in
      if (sets_effort(in, k)) {
        times(effort[in], flow[out]);
        times(effort[out], flow[in]);
      } else {
        divided(flow[out], effort[in]);
        divided(flow[in], effort[out]);
      }
    }
  }

  // The junction computes the "other" variable of its deciding bond: the flow of the bond that
  // brings the effort into a 0-junction, the effort of the bond that brings the flow into a
  // 1-junction, from sum(s * variable) = 0.
  void emit_junction(std::size_t k) {
    const bool zero = elements_[k].kind == ElementKind::Zero;
    const auto& attached = p_.graph.bonds_of(k);
    std::size_t decider = attached[0];
    for (std::size_t b : attached) {
      if (sets_effort(b, k) != zero) decider = b;
    }
    const double s0 = sign(decider, k);
    std::vector<Term> sum_terms;
    std::vector<std::uint32_t> reads;
    for (std::size_t b : attached) {
      if (b == decider) continue;
      const std::uint32_t var = zero ? p_.flow_slot[b] : p_.effort_slot[b];
      sum_terms.push_back({var, -s0 * sign(b, k)});
      reads.push_back(var);
    }
    Operation op;
    op.code = Code::sum;
    op.out = zero ? p_.flow_slot[decider] : p_.effort_slot[decider];
    emit(k, op, reads, std::move(sum_terms));
  }

  CompiledBondGraph::Plan& p_;
  const std::vector<Element>& elements_;
  const std::vector<Bond>& bonds_;
  std::vector<std::int64_t> state_of_element_;
  std::vector<std::int64_t> algebraic_of_element_;
  std::vector<PendingOp> pending_;
  // Moduli by (source, name, function, gain, offset): one slot per distinct signal.
  std::map<std::tuple<int, std::string, int, double, double>, std::uint32_t> modulus_slots_;
};

}  // namespace

void CompiledBondGraph::Plan::compile() {
  using namespace twomr::sim::plan;
  PlanBuilder builder(*this);
  builder.assign_slots();
  builder.number_states();
  std::vector<PendingOp> pending = builder.emit_operations();
  schedule(pending);
  fold_scalings();
  // Constants and signals of inputs leave the per-call plans: an instance writes them into its
  // values when it is created and when its inputs are set. Each slot has one writer, so nothing
  // else overwrites them.
  for (const Operation& op : ops) {
    if (op.code == Code::constant) {
      hoisted_constants.push_back({op.out, op.c});
    } else if (op.code == Code::signal && op.source == Source::input) {
      hoisted_signals.push_back({op.out, op.a, op.function, op.c, op.offset});
    }
  }
  operation_count = ops.size();
  folded_operation_count = folded_ops.size();
  full = lower(ops, terms);
  folded = lower(folded_ops, folded_terms);
  // ops and terms stay: flow probes are slices of them, and robots share the plan.
  folded_ops = {};
  folded_terms = {};
}

}  // namespace twomr::sim
