// CompiledBondGraph: an immutable plan, shared, and each instance's own inputs and values; the
// flow probes cut from a plan.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {

std::shared_ptr<const CompiledBondGraph::Plan> CompiledBondGraph::compile(BondGraph graph, CompileOptions options) {
  if (!(std::isfinite(options.energy_atol_scale) && options.energy_atol_scale > 0)) {
    throw InputError("energy_atol_scale", "energy_atol_scale must be finite and > 0");
  }
  auto compiled = std::make_shared<Plan>();
  compiled->options = options;
  compiled->build(std::move(graph));
  return compiled;
}

CompiledBondGraph::CompiledBondGraph(BondGraph graph, CompileOptions options)
    : CompiledBondGraph(compile(std::move(graph), options)) {}

CompiledBondGraph::CompiledBondGraph(std::shared_ptr<const Plan> plan) : impl_(std::make_unique<Impl>()) {
  if (!plan) throw std::invalid_argument("CompiledBondGraph: null plan");
  if (plan->report.path == CompileReport::Path::dae) {
    throw InputError("graph", "bond graph '" + plan->graph.name() + "' compiles to a DAE (" + plan->report.reason +
                                  "): run it as a BondGraphDae with an IdaIntegrator");
  }
  impl_->inputs.assign(plan->input_count, 0.0);
  impl_->values.assign(plan->slot_count, 0.0);
  for (const plan::HoistedConstant& c : plan->hoisted_constants) impl_->values[c.slot] = c.value;
  for (const plan::HoistedSignal& s : plan->hoisted_signals) impl_->values[s.slot] = plan::signal_value(s, 0.0);
  impl_->plan = std::move(plan);
}

CompiledBondGraph::~CompiledBondGraph() = default;

const std::shared_ptr<const CompiledBondGraph::Plan>& CompiledBondGraph::plan() const { return impl_->plan; }
const BondGraph& CompiledBondGraph::graph() const { return impl_->plan->graph; }
const std::vector<EffortSetter>& CompiledBondGraph::causality() const { return impl_->plan->causality; }
const CompileReport& CompiledBondGraph::report() const { return impl_->plan->report; }
const CompileReport& compile_report(const CompiledBondGraph::Plan& plan) { return plan.report; }
std::size_t CompiledBondGraph::operation_count() const { return impl_->plan->operation_count; }
std::size_t CompiledBondGraph::rhs_operation_count() const { return impl_->plan->folded_operation_count; }
std::size_t CompiledBondGraph::state_size() const { return impl_->plan->state_names.size(); }
std::vector<std::string> CompiledBondGraph::state_names() const { return impl_->plan->state_names; }

double CompiledBondGraph::atol_scale(std::size_t index) const {
  return index >= impl_->plan->dynamic_states ? impl_->plan->options.energy_atol_scale : 1.0;
}

std::size_t CompiledBondGraph::state_index(const std::string& element_name) const {
  const auto& names = impl_->plan->state_names;
  auto it = std::find(names.begin(), names.end(), element_name);
  if (it == names.end()) throw InputError("states." + element_name, "no state named '" + element_name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

std::vector<double> CompiledBondGraph::initial_state() const {
  const Plan& p = *impl_->plan;
  std::vector<double> x(state_size(), 0.0);
  for (std::size_t i = 0; i < p.dynamic_states; ++i) x[i] = p.graph.elements()[p.state_element[i]].initial;
  return x;
}

std::optional<std::size_t> CompiledBondGraph::supplied_energy_index() const { return impl_->plan->supplied_index; }
std::optional<std::size_t> CompiledBondGraph::dissipated_energy_index() const {
  return impl_->plan->dissipated_index;
}

std::size_t CompiledBondGraph::input_index(const std::string& name) const {
  const auto& names = impl_->plan->graph.inputs();
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw InputError("inputs." + name, "no input named '" + name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

void CompiledBondGraph::set_input(std::size_t index, double value) {
  Impl& w = *impl_;
  w.inputs.at(index) = value;
  for (const plan::HoistedSignal& s : w.plan->hoisted_signals) {
    if (s.input == index) w.values[s.slot] = plan::signal_value(s, value);
  }
}
void CompiledBondGraph::set_inputs(std::span<const double> values) {
  Impl& w = *impl_;
  if (values.size() != w.inputs.size()) throw std::invalid_argument("set_inputs: wrong number of inputs");
  std::copy(values.begin(), values.end(), w.inputs.begin());
  for (const plan::HoistedSignal& s : w.plan->hoisted_signals) w.values[s.slot] = plan::signal_value(s, w.inputs[s.input]);
}
double CompiledBondGraph::input(std::size_t index) const { return impl_->inputs.at(index); }

std::shared_ptr<const CompiledBondGraph::FlowProbe> CompiledBondGraph::flow_probe(std::span<const std::size_t> bonds) const {
  using plan::Code;
  using plan::Operation;
  const Plan& p = *impl_->plan;
  std::vector<bool> needed(p.slot_count, false);
  for (std::size_t bond : bonds) {
    // An eliminated capacitor's flow is the second pass of evaluate(), which a slice cannot run.
    for (const plan::Eliminated& e : p.eliminated) {
      if (e.report_slot == p.flow_slot.at(bond)) {
        throw InputError("bonds." + p.graph.bonds()[bond].name,
                         "the flow of bond '" + p.graph.bonds()[bond].name +
                             "' belongs to an eliminated capacitor: read it after evaluate()");
      }
    }
    needed[p.flow_slot.at(bond)] = true;
  }
  std::vector<bool> keep(p.ops.size(), false);
  for (std::size_t n = p.ops.size(); n-- > 0;) {
    const Operation& op = p.ops[n];
    if (!needed[op.out]) continue;
    keep[n] = true;
    switch (op.code) {
      case Code::constant:
      case Code::state: break;
      case Code::mul:
      case Code::div: needed[op.m] = true; needed[op.a] = true; break;
      case Code::scale:
      case Code::law: needed[op.a] = true; break;
      case Code::signal:
        if (op.source == plan::Source::slot) needed[op.a] = true;
        break;
      case Code::sum:
        for (std::uint32_t k = op.begin; k < op.end; ++k) needed[p.terms[k].slot] = true;
        break;
    }
  }
  std::vector<Operation> slice;
  for (std::size_t n = 0; n < p.ops.size(); ++n) {
    if (keep[n]) slice.push_back(p.ops[n]);
  }
  auto probe = std::make_shared<FlowProbe>();
  probe->plan = &p;
  probe->operation_count = slice.size();
  for (std::size_t bond : bonds) probe->slots.push_back(p.flow_slot.at(bond));
  probe->program = p.lower(slice, p.terms);
  return probe;
}

std::size_t CompiledBondGraph::operation_count(const FlowProbe& probe) { return probe.operation_count; }

std::size_t CompiledBondGraph::bond_index(const std::string& name) const {
  auto b = impl_->plan->graph.bond_index(name);
  if (!b) throw InputError("bonds." + name, "no bond named '" + name + "'");
  return *b;
}

double CompiledBondGraph::effort(std::size_t bond) const { return impl_->values[impl_->plan->effort_slot.at(bond)]; }
double CompiledBondGraph::flow(std::size_t bond) const { return impl_->values[impl_->plan->flow_slot.at(bond)]; }
double CompiledBondGraph::supplied_power() const { return impl_->last_supplied; }
double CompiledBondGraph::dissipated_power() const { return impl_->last_dissipated; }

double CompiledBondGraph::stored_energy(std::span<const double> x) const {
  const Plan& p = *impl_->plan;
  double e = 0;
  for (std::size_t i = 0; i < p.dynamic_states; ++i) e += p.stored_energy_weight[i] * x[i] * x[i];
  for (const plan::NonlinearEnergy& c : p.nonlinear_energy) e += plan::nonlinear_energy(c, x[c.state]);
  return e;
}

}  // namespace twomr::sim
