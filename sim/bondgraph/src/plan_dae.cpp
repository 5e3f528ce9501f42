// The DAE path (Plan::formulate_dae) and BondGraphDae, which runs it for IDA.
//
// What the sequential assignment cannot give an explicit causality is turned into algebraic
// variables, one element at a time as the assignment finds them, until it succeeds:
//   - storage in derivative causality: its effort (I) or flow (C) becomes an unknown z, which the
//     plan reads as it would a source's; its own residual is z = s * I * d/dt (its flow), the time
//     derivative taken along the states (their y') by one pass of the plan on dual numbers. That is
//     the constraint differentiated once, so the DAE is of index 1 for IDA;
//   - a resistive loop: one resistor of it (a nonlinear one first, since those need their flow)
//     tears it: its flow becomes an unknown z, which its law reads; its residual is z = the flow
//     the rest of the graph gives its bond.
// The plan is otherwise compiled as on the explicit path, so the states keep their order, and the
// algebraic variables come after them.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

bool is_source(ElementKind kind) {
  return kind == ElementKind::Se || kind == ElementKind::Sf || kind == ElementKind::MSe || kind == ElementKind::MSf;
}

// `g` with element k replaced, for the causality assignment only, by a source that imposes what
// its DAE role computes: an effort (Se) for an inertia in derivative causality and for a resistor
// that reads its flow, a flow (Sf) for a capacitor in derivative causality.
BondGraph with_source(const BondGraph& g, std::size_t k) {
  BondGraph out(g.name());
  for (const auto& in : g.inputs()) out.add_input(in);
  for (std::size_t n = 0; n < g.elements().size(); ++n) {
    Element e = g.elements()[n];
    if (n == k) {
      e.kind = e.kind == ElementKind::C ? ElementKind::Sf : ElementKind::Se;
      e.value = 0;
    }
    out.add(std::move(e));
  }
  for (const Bond& b : g.bonds()) out.bond(b.name, b.from, b.to);
  return out;
}

std::string quoted(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

}  // namespace

void CompiledBondGraph::Plan::formulate_dae(const BondGraph& given, const CausalityError& original) {
  const auto& elements = given.elements();
  const std::size_t n = elements.size();
  dae_role.assign(n, DaeRole::none);
  BondGraph modified = given;
  CausalityError current = original;
  std::vector<CompileReport::Algebraic> found;
  for (std::size_t guard = 0;; ++guard) {
    if (guard > n) throw current;
    switch (current.kind()) {
      case CausalityError::Kind::derivative: {
        const std::size_t d = *given.element_index(current.elements().front());
        if (dae_role[d] != DaeRole::none) throw current;
        // A variable fixed by a source has a derivative the graph does not know (a source's is
        // not part of it): the remedy in the message is the way out.
        if (current.elements().size() > 1) {
          const auto cause = given.element_index(current.elements()[1]);
          if (cause && is_source(elements[*cause].kind)) throw current;
        }
        for (const Element& e : elements) {
          if ((e.kind == ElementKind::MSe || e.kind == ElementKind::MSf || e.kind == ElementKind::MTF ||
               e.kind == ElementKind::MGY) &&
              e.signal.source == Signal::Source::state && e.signal.name == elements[d].name) {
            throw CausalityError(current.kind(), current.elements(), current.junction(),
                                 std::string(current.what()) + " (as a DAE it has no state, which '" + e.name +
                                     "' reads)");
          }
        }
        dae_role[d] = DaeRole::derivative_storage;
        found.push_back({elements[d].name, elements[d].kind == ElementKind::I ? "effort" : "flow",
                         "derivative causality", {}, current.junction()});
        modified = with_source(modified, d);
        break;
      }
      case CausalityError::Kind::algebraic_loop: {
        std::vector<std::string> resistors;
        for (const std::string& name : current.elements()) {
          const auto k = given.element_index(name);
          if (k && elements[*k].kind == ElementKind::R && dae_role[*k] == DaeRole::none) resistors.push_back(name);
        }
        if (resistors.empty()) throw current;
        std::size_t tear = *given.element_index(resistors.front());
        for (const std::string& name : resistors) {
          const std::size_t k = *given.element_index(name);
          if (!elements[k].law.invertible()) {
            tear = k;
            break;
          }
        }
        dae_role[tear] = DaeRole::torn_resistor;
        found.push_back({elements[tear].name, "flow", "algebraic loop", resistors, current.junction()});
        modified = with_source(modified, tear);
        break;
      }
      case CausalityError::Kind::conflict: {
        std::string torn;
        for (std::size_t k = 0; k < n; ++k) {
          if (dae_role[k] == DaeRole::torn_resistor) torn += (torn.empty() ? "'" : ", '") + elements[k].name + "'";
        }
        if (torn.empty()) throw current;
        throw CausalityError(current.kind(), current.elements(), current.junction(),
                             std::string(current.what()) + " (once resistor(s) " + torn +
                                 " tear the resistive loop; to make the graph solvable, give one resistor of "
                                 "the loop a linear law, or add a storage element to the loop)");
      }
    }
    try {
      causality = assign_causality(modified);
      break;
    } catch (const CausalityError& e) {
      current = e;
    }
  }
  graph = given;
  report.path = CompileReport::Path::dae;
  std::vector<std::string> names;
  for (const auto& a : found) names.push_back(a.element);
  report.reason = "no explicit causality: " + quoted(names) +
                  " solved as algebraic variables of a DAE (storage in derivative causality keeps its "
                  "effort or flow, a resistive loop is torn at one resistor's flow)";
  report.algebraic = std::move(found);
  compile();

  // What each slot depends on: the states, the algebraic variables, the time, and whether
  // nonlinearly in the states.
  const std::size_t states = state_names.size();
  std::vector<bool> varying(slot_count, false), on_z(slot_count, false), on_time(slot_count, false),
      nonlinear(slot_count, false);
  auto mark = [&](std::uint32_t out, std::uint32_t in) {
    varying[out] = varying[out] || varying[in];
    on_z[out] = on_z[out] || on_z[in];
    on_time[out] = on_time[out] || on_time[in];
    nonlinear[out] = nonlinear[out] || nonlinear[in];
  };
  for (const Operation& op : ops) {
    switch (op.code) {
      case Code::constant: break;
      case Code::state:
        if (op.a < states) varying[op.out] = true;
        else on_z[op.out] = true;
        break;
      case Code::scale: mark(op.out, op.a); break;
      case Code::sum:
        for (std::uint32_t t = op.begin; t < op.end; ++t) mark(op.out, terms[t].slot);
        break;
      case Code::mul:
      case Code::div:
        mark(op.out, op.a);
        mark(op.out, op.m);
        if (varying[op.m] || on_time[op.m]) nonlinear[op.out] = true;
        break;
      case Code::law:
        mark(op.out, op.a);
        if (varying[op.a]) nonlinear[op.out] = true;
        break;
      case Code::signal:
        switch (op.source) {
          case Source::time: on_time[op.out] = true; break;
          case Source::input: break;
          case Source::state:
            varying[op.out] = true;
            if (op.a >= states) on_z[op.out] = true;
            if (op.function != Signal::Function::linear) nonlinear[op.out] = true;
            break;
          case Source::slot:
            mark(op.out, op.a);
            if (varying[op.a] && op.function != Signal::Function::linear) nonlinear[op.out] = true;
            break;
        }
        break;
    }
  }
  for (const Algebraic& a : algebraic) {
    if (!a.derivative) continue;
    const Element& e = elements[a.element];
    const std::string variable = e.kind == ElementKind::I ? "flow" : "effort";
    std::string why;
    if (on_z[a.residual_slot]) {
      why = "its " + variable + " depends on another algebraic variable (a DAE of index above 1)";
    } else if (on_time[a.residual_slot]) {
      why = "its " + variable + " depends on the time through a signal, whose derivative the plan does not have";
    } else if (nonlinear[a.residual_slot]) {
      why = "its " + variable + " is a nonlinear function of the states (a modulated two-port or a signal on its "
            "chain)";
    }
    if (!why.empty()) {
      std::string message = original.what();
      const std::string remedy = " To make the graph solvable:";
      const std::size_t at = message.find(remedy);
      message.insert(at == std::string::npos ? message.size() : at,
                     " As a DAE, '" + e.name + "' cannot be formulated either: " + why + ".");
      throw CausalityError(CausalityError::Kind::derivative, original.elements(), original.junction(), message);
    }
  }
}

// BondGraphDae ----------------------------------------------------------------------------------

using Plan = CompiledBondGraph::Plan;

struct BondGraphDae::Impl {
  std::shared_ptr<const CompiledBondGraph::Plan> plan;
  std::vector<double> inputs, values, xdot;
  std::vector<Dual> dual_y, dual_values, dual_xdot;
  bool has_derivative_storage = false;
  double last_supplied = 0, last_dissipated = 0;

  std::size_t states() const { return plan->state_names.size(); }
  std::size_t size() const { return plan->state_names.size() + plan->algebraic.size(); }
  void write_hoisted() {
    for (const HoistedConstant& c : plan->hoisted_constants) {
      values[c.slot] = c.value;
      dual_values[c.slot] = Dual{c.value};
    }
    for (const HoistedSignal& s : plan->hoisted_signals) {
      values[s.slot] = signal_value(s, inputs[s.input]);
      dual_values[s.slot] = signal_value(s, Dual{inputs[s.input]});
    }
  }
};

BondGraphDae::BondGraphDae(BondGraph graph, CompileOptions options)
    : BondGraphDae(CompiledBondGraph::compile(std::move(graph), options)) {}

BondGraphDae::BondGraphDae(std::shared_ptr<const CompiledBondGraph::Plan> plan) : impl_(std::make_unique<Impl>()) {
  if (!plan) throw std::invalid_argument("BondGraphDae: null plan");
  if (plan->report.path == CompileReport::Path::eliminated) {
    throw InputError("graph", "bond graph '" + plan->graph.name() +
                                  "' was compiled with storage eliminated: run it as a CompiledBondGraph");
  }
  Impl& w = *impl_;
  w.plan = std::move(plan);
  w.inputs.assign(w.plan->input_count, 0.0);
  w.values.assign(w.plan->slot_count, 0.0);
  w.dual_values.assign(w.plan->slot_count, Dual{});
  w.xdot.assign(w.states(), 0.0);
  w.dual_xdot.assign(w.states(), Dual{});
  w.dual_y.assign(w.size(), Dual{});
  for (const Algebraic& a : w.plan->algebraic) w.has_derivative_storage = w.has_derivative_storage || a.derivative;
  w.write_hoisted();
}

BondGraphDae::~BondGraphDae() = default;

const CompileReport& BondGraphDae::report() const { return impl_->plan->report; }
const BondGraph& BondGraphDae::graph() const { return impl_->plan->graph; }
const std::vector<EffortSetter>& BondGraphDae::causality() const { return impl_->plan->causality; }
std::size_t BondGraphDae::state_size() const { return impl_->size(); }

std::vector<bool> BondGraphDae::differential() const {
  std::vector<bool> d(impl_->size(), false);
  std::fill(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(impl_->states()), true);
  return d;
}

std::vector<std::string> BondGraphDae::state_names() const {
  const Plan& p = *impl_->plan;
  std::vector<std::string> names = p.state_names;
  for (const Algebraic& a : p.algebraic) {
    const Element& e = p.graph.elements()[a.element];
    names.push_back(e.name + (a.derivative && e.kind == ElementKind::I ? ".effort" : ".flow"));
  }
  return names;
}

double BondGraphDae::atol_scale(std::size_t index) const {
  const Plan& p = *impl_->plan;
  return index >= p.dynamic_states && index < p.state_names.size() ? p.options.energy_atol_scale : 1.0;
}

std::size_t BondGraphDae::state_index(const std::string& name) const {
  const std::vector<std::string> names = state_names();
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw InputError("states." + name, "no state named '" + name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

std::vector<double> BondGraphDae::initial_state() const {
  const Plan& p = *impl_->plan;
  std::vector<double> y(impl_->size(), 0.0);
  for (std::size_t i = 0; i < p.dynamic_states; ++i) y[i] = p.graph.elements()[p.state_element[i]].initial;
  return y;
}

std::vector<double> BondGraphDae::initial_derivative_guess() const { return std::vector<double>(impl_->size(), 0.0); }
std::optional<std::size_t> BondGraphDae::supplied_energy_index() const { return impl_->plan->supplied_index; }
std::optional<std::size_t> BondGraphDae::dissipated_energy_index() const { return impl_->plan->dissipated_index; }

std::size_t BondGraphDae::input_index(const std::string& name) const {
  const auto& names = impl_->plan->graph.inputs();
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw InputError("inputs." + name, "no input named '" + name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

void BondGraphDae::set_input(std::size_t index, double value) {
  impl_->inputs.at(index) = value;
  impl_->write_hoisted();
}

void BondGraphDae::residual(double t, std::span<const double> y, std::span<const double> yp, std::span<double> r) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  const std::size_t n = w.states();
  p.run<double>(p.full, t, y.data(), w.values.data(), w.xdot.data(), w.last_supplied, w.last_dissipated);
  for (std::size_t i = 0; i < n; ++i) r[i] = yp[i] - w.xdot[i];
  for (const Algebraic& a : p.algebraic) {
    if (!a.derivative) r[a.index] = y[a.index] - w.values[a.residual_slot];
  }
  if (!w.has_derivative_storage) return;
  // d/dt of the storage's variable along the states: the plan on duals in the direction y'.
  for (std::size_t i = 0; i < w.size(); ++i) w.dual_y[i] = Dual{y[i], i < n ? yp[i] : 0.0};
  Dual sup{}, dis{};
  p.run<Dual>(p.full, t, w.dual_y.data(), w.dual_values.data(), w.dual_xdot.data(), sup, dis);
  for (const Algebraic& a : p.algebraic) {
    if (a.derivative) r[a.index] = y[a.index] - a.gain * w.dual_values[a.residual_slot].d;
  }
}

void BondGraphDae::jacobian(double t, double cj, std::span<const double> y, std::span<const double>,
                            std::span<double> jac) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  const std::size_t n = w.states(), size = w.size();
  std::fill(jac.begin(), jac.end(), 0.0);
  for (std::size_t i = 0; i < size; ++i) w.dual_y[i] = Dual{y[i], 0.0};
  for (std::size_t k = 0; k < size; ++k) {
    // Nothing depends on the energy states: their columns hold only dF/dy' = cj.
    if (k >= p.dynamic_states && k < n) {
      jac[k + k * size] = cj;
      continue;
    }
    w.dual_y[k].d = 1.0;
    Dual sup{}, dis{};
    p.run<Dual>(p.full, t, w.dual_y.data(), w.dual_values.data(), w.dual_xdot.data(), sup, dis);
    for (std::size_t i = 0; i < n; ++i) jac[i + k * size] = (i == k ? cj : 0.0) - w.dual_xdot[i].d;
    for (const Algebraic& a : p.algebraic) {
      // A storage's variable is linear in the states (compile checks), so its residual depends on
      // y only through z itself, and on y' through the variable's gradient.
      const double d = w.dual_values[a.residual_slot].d;
      jac[a.index + k * size] = (a.index == k ? 1.0 : 0.0) - (a.derivative ? cj * a.gain * d : d);
    }
    w.dual_y[k].d = 0.0;
  }
}

void BondGraphDae::evaluate(double t, std::span<const double> y) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  p.run<double>(p.full, t, y.data(), w.values.data(), w.xdot.data(), w.last_supplied, w.last_dissipated);
}

std::size_t BondGraphDae::bond_index(const std::string& name) const {
  auto b = impl_->plan->graph.bond_index(name);
  if (!b) throw InputError("bonds." + name, "no bond named '" + name + "'");
  return *b;
}
double BondGraphDae::effort(std::size_t bond) const { return impl_->values[impl_->plan->effort_slot.at(bond)]; }
double BondGraphDae::flow(std::size_t bond) const { return impl_->values[impl_->plan->flow_slot.at(bond)]; }
double BondGraphDae::supplied_power() const { return impl_->last_supplied; }
double BondGraphDae::dissipated_power() const { return impl_->last_dissipated; }

double BondGraphDae::stored_energy(std::span<const double> y) const {
  const Plan& p = *impl_->plan;
  double e = 0;
  for (std::size_t i = 0; i < p.dynamic_states; ++i) e += p.stored_energy_weight[i] * y[i] * y[i];
  for (const plan::NonlinearEnergy& c : p.nonlinear_energy) e += plan::nonlinear_energy(c, y[c.state]);
  for (const Algebraic& a : p.algebraic) {
    if (!a.derivative) continue;
    const double v = impl_->values[a.residual_slot];
    e += 0.5 * std::abs(a.gain) * v * v;
  }
  return e;
}

}  // namespace twomr::sim
