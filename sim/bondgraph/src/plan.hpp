#pragma once
// The compiled plan's internals, shared by its stages; not part of the public API.
//
//   plan_compile.cpp    the graph's variables as slots, one operation per element law
//   plan_schedule.cpp   the operations in an order where each reads only slots already written
//   plan_fold.cpp       scalings folded into the junction sums that read them (rhs and Jacobian)
//   plan_lower.cpp      a scheduled plan as byte code (plan_records.hpp)
//   plan_interpret.cpp  the byte code run on doubles (rhs, evaluate) and duals (Jacobian)
//   plan_instance.cpp   CompiledBondGraph: a plan shared by instances with their own inputs
//
// Every effort and flow becomes a slot of one value array; variables that a junction makes equal
// (the efforts at a 0-junction, the flows at a 1-junction) share one slot, so junctions cost only
// their sum. Each slot is written by exactly one operation, and the operations are sorted so that
// each reads only slots already written. The same plan runs on doubles (rhs) and on dual numbers
// (one Jacobian column per pass, forward-mode differentiation).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bond_graph_internal.hpp"
#include "dual.hpp"
#include "plan_records.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim::plan {

enum class Code : std::uint8_t { constant, state, scale, sum, signal, mul, div, law };

struct Term {
  std::uint32_t slot;
  double coefficient;
};

struct Operation {
  Code code = Code::constant;
  std::uint32_t out = 0;
  std::uint32_t a = 0;      // input slot / state index / signal source index
  std::uint32_t m = 0;      // modulus slot (mul, div); law index (law)
  std::uint32_t begin = 0;  // terms of a sum
  std::uint32_t end = 0;
  double c = 1;             // coefficient; signal gain
  double offset = 0;        // signal offset
  Source source = Source::slot;
  Signal::Function function = Signal::Function::linear;
};

// A nonlinear law: saturation and sharpness for atan and tanh, sharpness the damping for
// hunt_crossley, saturation the stiffness and sharpness the exponent for one_sided_power.
struct Law {
  LawKind kind;
  double saturation = 0;
  double sharpness = 0;
  std::shared_ptr<const detail::CustomLaw> custom;
};

// A nonlinear capacitor's stored energy: stiffness * max(x[state], 0)^(exponent + 1) / (exponent + 1).
struct NonlinearEnergy {
  std::uint32_t state;
  double stiffness;
  double exponent;
};
inline double nonlinear_energy(const NonlinearEnergy& e, double q) {
  return q > 0 ? e.stiffness * std::pow(q, e.exponent + 1) / (e.exponent + 1) : 0.0;
}

struct Derivative {
  std::uint32_t state;
  std::uint32_t slot;
  double sign;
};

struct PowerTerm {
  std::uint32_t effort_slot;
  std::uint32_t flow_slot;
  double sign;
};

// Constants and signals of inputs are not in the programs: they change only when an instance is
// created or its inputs are set, and are written into the instance's values then.
struct HoistedConstant {
  std::uint32_t slot;
  double value;
};

struct HoistedSignal {  // v[slot] = gain * function(inputs[input]) + offset
  std::uint32_t slot;
  std::uint32_t input;
  Signal::Function function;
  double gain;
  double offset;
};

template <class T>
T signal_value(const HoistedSignal& s, T input) {
  return s.gain * apply_function(s.function, input) + T{s.offset};
}

// An element eliminated from derivative causality (plan_eliminate.cpp): the null source that
// stands for it writes `slot` (0 for the dynamics); evaluate() runs the plan a second time with
// its true effort (I) or flow (C) there, gain * xdot[state], which reaches every variable of the
// rigid chain, and leaves that value in report_slot, where the bond's accessor reads it.
struct Eliminated {
  std::uint32_t slot;
  std::uint32_t report_slot;
  std::uint32_t state;
  double gain;
};

// An algebraic variable of the DAE path (plan_dae.cpp), y[index] with y = [states, algebraic]:
//   derivative storage  its effort (I) or flow (C), written into read_slot for the plan; residual
//                       y[index] - gain * d/dt v[residual_slot] (gain = s * inertance or capacitance,
//                       residual_slot its flow (I) or effort (C), a linear function of the states)
//   torn resistor       its flow, which its law reads from read_slot; residual y[index] -
//                       v[residual_slot], the flow the rest of the graph gives its bond
struct Algebraic {
  std::size_t element;
  bool derivative;
  std::uint32_t index;
  std::uint32_t read_slot;
  std::uint32_t residual_slot;
  double gain;
};
enum class DaeRole : std::uint8_t { none, derivative_storage, torn_resistor };

// An operation before scheduling, with the element that owns it and the slots it reads.
struct PendingOp {
  Operation op;
  std::vector<Term> terms;
  std::vector<std::uint32_t> reads;
  std::size_t element;
};

}  // namespace twomr::sim::plan

namespace twomr::sim {

// The immutable part of a compiled graph: what every instance running the graph shares.
struct CompiledBondGraph::Plan {
  BondGraph graph;
  std::vector<EffortSetter> causality;
  CompileOptions options;
  CompileReport report;
  // Per element of graph: the stand-in of an eliminated storage element (it supplies no power).
  std::vector<bool> null_source;
  std::vector<plan::Eliminated> eliminated;
  // The DAE path: per element its role (empty on the other paths), and the algebraic variables.
  std::vector<plan::DaeRole> dae_role;
  std::vector<plan::Algebraic> algebraic;

  // Compilation: every effort and flow, scheduled (ops), and the same with scalings folded into
  // the junction sums that read them (folded_ops, fold_scalings), which leaves the folded slots
  // unwritten. Both are lowered into Programs; the folded ones are then dropped, the full ones
  // kept for flow probes.
  std::vector<plan::Operation> ops;
  std::vector<plan::Term> terms;
  std::vector<plan::Operation> folded_ops;
  std::vector<plan::Term> folded_terms;
  std::size_t operation_count = 0, folded_operation_count = 0;

  plan::Program full;    // what evaluate() runs
  plan::Program folded;  // what rhs() and jacobian() run
  std::vector<plan::HoistedConstant> hoisted_constants;
  std::vector<plan::HoistedSignal> hoisted_signals;
  std::vector<plan::Law> laws;
  std::vector<plan::Derivative> derivatives;
  std::vector<plan::PowerTerm> supplied, dissipated;
  std::vector<std::uint32_t> effort_slot, flow_slot;  // per bond
  std::vector<std::string> state_names;
  std::vector<std::size_t> state_element;  // element index per dynamic state
  std::vector<double> stored_energy_weight;  // 1/(2*I) or 1/(2*C) per dynamic state, 0 for FI and nonlinear C
  std::vector<plan::NonlinearEnergy> nonlinear_energy;  // per nonlinear C
  std::size_t dynamic_states = 0;
  std::optional<std::size_t> supplied_index, dissipated_index;
  std::size_t input_count = 0;
  std::size_t slot_count = 0;

  // plan_eliminate.cpp: causality for `given`, eliminating linear storage in derivative
  // causality where a rigid chain ties it to other storage, then compile(); fills report.
  void build(BondGraph given);
  // plan_eliminate.cpp: the eliminated path for `given`, whose assignment threw `original`.
  void eliminate(const BondGraph& given, const CausalityError& original);
  // plan_dae.cpp: the DAE path for `given` (storage in derivative causality kept as algebraic
  // efforts or flows, resistive loops torn); throws CausalityError for what it cannot formulate.
  void formulate_dae(const BondGraph& given, const CausalityError& original);
  // plan_compile.cpp: everything above from graph, causality and options.
  void compile();
  // plan_schedule.cpp: `pending` in an order where each operation reads only slots written before
  // it, into ops and terms; throws CausalityError for two writers of a slot, a read of a slot
  // nothing writes, or a cycle (an algebraic loop through a modulating signal).
  void schedule(std::vector<plan::PendingOp>& pending);
  // plan_fold.cpp: folded_ops and folded_terms from ops and terms.
  void fold_scalings();
  // plan_lower.cpp: a scheduled plan (ops or a part of them, in their order) as byte code.
  plan::Program lower(const std::vector<plan::Operation>& plan, const std::vector<plan::Term>& plan_terms) const;

  // plan_interpret.cpp: a program on (t, x) into the values v, the derivatives xdot and the powers.
  template <class T>
  void run(const plan::Program& program, double t, const T* x, T* v, T* xdot, T& supplied_power,
           T& dissipated_power) const;
  // The batches of a program alone: the values of its slots, no derivatives or powers.
  template <class T>
  void run_batches(const plan::Program& program, double t, const T* x, T* v) const;
  template <plan::LawKind L, class T>
  const std::byte* run_laws(const std::byte* pc, std::uint32_t count, T* v) const;
};

// What one instance owns: its inputs and the values of its last evaluation (the hoisted slots
// always hold their current values).
struct CompiledBondGraph::Impl {
  std::shared_ptr<const Plan> plan;
  std::vector<double> inputs;
  std::vector<double> values;
  double last_supplied = 0, last_dissipated = 0;
};

// A slice of the full plan: the operations that the wanted flows depend on, in plan order, lowered
// like any plan. Each kept operation reads what it reads in the full plan, so its value is the same
// bit for bit.
struct CompiledBondGraph::FlowProbe {
  const Plan* plan = nullptr;
  plan::Program program;
  std::vector<std::size_t> slots;  // the flow slots of the bonds it was made for, in their order
  std::size_t operation_count = 0;
};

}  // namespace twomr::sim
