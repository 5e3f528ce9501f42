#pragma once
// A general bond-graph engine.
//
//   BondGraph (structure + parameters, built once)
//     -> assign_causality()      sequential causality assignment (SCAP)
//     -> CompiledBondGraph       a flat evaluation plan; an OdeSystem for the Integrator
//
// Conventions (docs/bondgraph-format.md):
// - A bond carries power e*f from `from` to `to` (the half arrow points at `to`).
// - A storage/resistor/source element sees the power s*e*f flowing INTO it, with s = +1 when the
//   bond points at the element and -1 when it leaves it: I: dp/dt = s*e, f = p/I;
//   C: dq/dt = s*f, e = q/C (or e = psi(q), CapacitorLaw); R: e = law(s*f) (the law of the flow
//   into it, so s*e*f >= 0 for a passive law whatever the bond's direction), times the value of
//   its modulating signal if it has one; FI (flow integrator): dx/dt = s*f, e = 0.
// - TF and MTF (one bond in, one bond out): e_in = n*e_out, f_out = n*f_in.
// - GY and MGY (one bond in, one bond out): e_in = r*f_out, e_out = r*f_in.
// - Modulated elements take a Signal: value = gain*function(source) + offset, where the source is
//   the time, an input, a state, or the effort or flow of a named bond.
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>

#include "twomr/core/errors.hpp"
#include "twomr/ode/dae_system.hpp"
#include "twomr/ode/ode_system.hpp"

namespace twomr::sim {

enum class ElementKind { Se, Sf, MSe, MSf, R, C, I, TF, GY, MTF, MGY, Zero, One, FI };
std::string to_string(ElementKind kind);  // "Se", ..., "0", "1", "FI"
std::optional<ElementKind> parse_element_kind(const std::string& text);

struct Signal {
  enum class Source { time, input, state, effort, flow };
  enum class Function { linear, sin, cos };
  Source source = Source::input;
  std::string name;  // input name, state-owning element (I, C, FI), or bond name; unused for time
  Function function = Function::linear;
  double gain = 1.0;
  double offset = 0.0;

  static Signal time(double gain = 1.0);
  static Signal input(std::string name, double gain = 1.0);
  static Signal state(std::string element, Function function = Function::linear, double gain = 1.0);
  static Signal effort(std::string bond, double gain = 1.0);
  static Signal flow(std::string bond, double gain = 1.0);
};

// Constitutive law of a resistor, e = phi(f_in), f_in the flow into the resistor; with a
// modulation, e = m * phi(f_in), m the signal's value (a force that scales a friction law, say).
// A modulated or nonlinear law needs flow-in causality.
struct ResistorLaw {
  enum class Kind { linear, atan, tanh, custom, hunt_crossley };
  Kind kind = Kind::linear;
  double resistance = 0;   // linear: e = resistance * f
  double saturation = 0;   // atan: e = saturation * (2/pi) * atan(sharpness * f); tanh: saturation * tanh(...)
  double sharpness = 0;
  // hunt_crossley: e = max(-1, damping * f) (damping in s per unit flow). Modulated by a contact
  // spring's effort k delta^n it is the damping part of a Hunt-Crossley normal force
  // k delta^n (1 + c delta_dot) that never pulls: k delta^n max(-1, c delta_dot), passive.
  double damping = 0;
  std::string custom_name;  // custom: a law registered with register_resistor_law
  std::optional<Signal> modulation;  // e = value * phi(f); the value must not be negative

  static ResistorLaw linear(double resistance);
  static ResistorLaw atan(double saturation, double sharpness);
  static ResistorLaw tanh(double saturation, double sharpness);
  static ResistorLaw custom(std::string name);
  static ResistorLaw hunt_crossley(double damping);
  // This law times the signal's value.
  ResistorLaw modulated_by(Signal signal) const;
  // A law that takes either causality: linear and unmodulated.
  bool invertible() const { return kind == Kind::linear && !modulation; }
};

// Constitutive law of a capacitor, e = psi(q), q its displacement.
struct CapacitorLaw {
  enum class Kind { linear, one_sided_power };
  Kind kind = Kind::linear;  // linear: e = q / capacitance (the element's value)
  // one_sided_power: e = stiffness * max(q, 0)^exponent, a contact spring that only pushes
  // (q the overlap); stored energy stiffness * max(q, 0)^(exponent + 1) / (exponent + 1).
  double stiffness = 0;
  double exponent = 1;  // >= 1, so that the law has a derivative everywhere

  static CapacitorLaw linear();
  static CapacitorLaw one_sided_power(double stiffness, double exponent);
  bool is_linear() const { return kind == Kind::linear; }
};

// A user-supplied resistor law e = phi(f) with its derivative (for the analytic Jacobian).
// Registered laws can be named in JSON files. Thread-safe; a name can be registered once.
void register_resistor_law(const std::string& name, std::function<double(double)> phi,
                           std::function<double(double)> dphi_df);

struct Element {
  std::string name;
  ElementKind kind = ElementKind::Zero;
  // Se: effort; Sf: flow; I: inertance; C: capacitance; TF: modulus n; GY: modulus r.
  double value = 0;
  Signal signal;        // MSe/MSf value, MTF/MGY modulus
  ResistorLaw law;      // R
  CapacitorLaw capacitor_law;  // C (linear: value is the capacitance; otherwise value is unused)
  double initial = 0;   // initial state of I (momentum), C (displacement), FI (value)
};

struct Bond {
  std::string name;
  std::string from;  // power flows from this element ...
  std::string to;    // ... to this one
};

class BondGraph {
 public:
  explicit BondGraph(std::string name = "");

  const std::string& name() const { return name_; }
  const std::vector<Element>& elements() const { return elements_; }
  const std::vector<Bond>& bonds() const { return bonds_; }
  const std::vector<std::string>& inputs() const { return inputs_; }

  // Building. Names are checked for uniqueness at once (InputError naming the duplicate); the rest
  // is checked by validate(), which compilation calls.
  BondGraph& add_input(const std::string& name);
  BondGraph& add(Element element);
  BondGraph& se(const std::string& name, double effort);
  BondGraph& sf(const std::string& name, double flow);
  BondGraph& mse(const std::string& name, Signal signal);
  BondGraph& msf(const std::string& name, Signal signal);
  BondGraph& r(const std::string& name, double resistance);
  BondGraph& r(const std::string& name, ResistorLaw law);
  BondGraph& c(const std::string& name, double capacitance, double initial_displacement = 0);
  BondGraph& c(const std::string& name, CapacitorLaw law, double initial_displacement = 0);
  BondGraph& i(const std::string& name, double inertance, double initial_momentum = 0);
  BondGraph& tf(const std::string& name, double modulus);
  BondGraph& gy(const std::string& name, double modulus);
  BondGraph& mtf(const std::string& name, Signal modulus);
  BondGraph& mgy(const std::string& name, Signal modulus);
  BondGraph& zero(const std::string& name);
  BondGraph& one(const std::string& name);
  BondGraph& fi(const std::string& name, double initial = 0);
  BondGraph& bond(const std::string& name, const std::string& from, const std::string& to);

  std::optional<std::size_t> element_index(const std::string& name) const;
  std::optional<std::size_t> bond_index(const std::string& name) const;
  const Element& element(const std::string& name) const;  // throws InputError
  // Bonds attached to an element, in the order they were added.
  const std::vector<std::size_t>& bonds_of(std::size_t element) const { return attached_[element]; }

  // Structure and parameters: every bond joins two existing elements, port counts and directions
  // fit the kinds, parameters are finite and in range, signals name existing things.
  // Throws InputError whose field names the element or bond ("elements.m_x.inertance").
  void validate() const;

 private:
  void add_name(const std::string& name, const char* what);
  // A signal's parameters are finite and it names an existing input, state or bond.
  void check_signal(const Element& e, const std::string& label, const std::string& field, const Signal& s) const;
  std::string name_;
  std::vector<Element> elements_;
  std::vector<Bond> bonds_;
  std::vector<std::string> inputs_;
  // Looked up for every bond added, never iterated.
  std::unordered_map<std::string, std::size_t> element_by_name_, bond_by_name_;
  std::vector<std::vector<std::size_t>> attached_;
};

// Which end of each bond sets its effort (the other end sets its flow).
enum class EffortSetter { from, to };

class CausalityError : public InputError {
 public:
  enum class Kind { derivative, algebraic_loop, conflict };
  CausalityError(Kind kind, std::vector<std::string> elements, std::string junction,
                 const std::string& message);
  Kind kind() const { return kind_; }
  const std::vector<std::string>& elements() const { return elements_; }
  const std::string& junction() const { return junction_; }

 private:
  Kind kind_;
  std::vector<std::string> elements_;
  std::string junction_;
};

// Sequential causality assignment: sources, then storage in preferred integral causality, each
// propagated through junctions, TF and GY. Derivative causality, algebraic loops (bonds left
// without causality, i.e. resistors whose causality nothing fixes) and conflicts are thrown as
// CausalityError naming the elements and the junction. Indexed like g.bonds().
std::vector<EffortSetter> assign_causality(const BondGraph& g);

// What the compiler made of a graph: which path it took and why, and what it eliminated.
struct CompileReport {
  enum class Path {
    explicit_ode,  // every storage element in integral causality: the graph as given, x' = f(t, x)
    eliminated,    // storage in derivative causality eliminated exactly, then x' = f(t, x)
    dae,           // F(t, y, y') = 0 with algebraic variables, for IDA: run it as a BondGraphDae
  };
  // A linear storage element whose variable a rigid chain of junctions and constant two-ports
  // ties to another storage element's: it is no state of its own, its inertance (capacitance) is
  // reflected onto the other one, and its effort (flow) is computed from the other's derivative.
  struct Elimination {
    std::string element;               // the I or C in derivative causality
    std::string onto;                  // the I or C whose state stands for both
    std::vector<std::string> through;  // the junctions and two-ports between them, from element
    // element's flow (I) or effort (C) = ratio * onto's flow (I) or effort (C).
    double ratio = 0;
    double reflected = 0;  // ratio^2 * element's inertance or capacitance
    double total = 0;      // onto's inertance or capacitance once every reflection is added
  };
  // An algebraic variable of the DAE path: the effort (I) or flow (C) of storage kept in derivative
  // causality, or the flow of a resistor that tears a resistive loop (a loop of resistors whose
  // causality no source or storage fixes), named with the loop's elements and junction.
  struct Algebraic {
    std::string element;
    std::string variable;           // "effort" or "flow"
    std::string cause;              // "derivative causality" or "algebraic loop"
    std::vector<std::string> loop;  // algebraic loop: the resistors in it
    std::string junction;           // where the loop closes, or where the storage's variable is fixed
  };
  Path path = Path::explicit_ode;
  std::string reason;
  std::vector<Elimination> eliminations;
  std::vector<Algebraic> algebraic;
};
std::string to_string(CompileReport::Path path);  // "explicit", "eliminated", "dae"
nlohmann::json to_json(const CompileReport& report);

struct CompileOptions {
  bool track_energy = true;  // append the states "energy.supplied" and "energy.dissipated" (J)
  // The energy integrals grow with the run and feed nothing back: a looser absolute floor for
  // them (atol * this) keeps the step sizes set by the dynamics.
  double energy_atol_scale = 1e3;
  // Storage in derivative causality that a rigid chain ties to other storage: eliminated exactly
  // (true), or kept with its own effort (flow) as an algebraic variable of the DAE path (false).
  bool eliminate_dependent_storage = true;
};

// The compiled plan. Evaluating rhs() allocates nothing and looks nothing up by name.
// An instance is an immutable Plan (the graph, its causality, names and evaluation plans), which
// instances running the same graph share, and the instance's own inputs and workspace. An instance
// is not thread-safe (use one per integrator); a Plan is never modified after compile(), so
// instances on one Plan may run on different threads.
class CompiledBondGraph : public OdeSystem {
 public:
  struct Plan;  // defined in src/plan.hpp

  // Compiles the graph (assign_causality, then the plans); throws InputError / CausalityError.
  // A graph whose only causal fault is linear storage in derivative causality tied rigidly to
  // other storage is compiled with those elements eliminated (CompileReport::Path::eliminated);
  // one with other storage in derivative causality, or with resistive loops, as a DAE
  // (CompileReport::Path::dae, run by BondGraphDae). The constructors below take the explicit and
  // eliminated paths only (InputError otherwise).
  static std::shared_ptr<const Plan> compile(BondGraph graph, CompileOptions options = {});
  explicit CompiledBondGraph(BondGraph graph, CompileOptions options = {});
  // A new instance on an existing plan, with its own inputs (all zero) and workspace.
  explicit CompiledBondGraph(std::shared_ptr<const Plan> plan);
  ~CompiledBondGraph() override;
  CompiledBondGraph(const CompiledBondGraph&) = delete;
  CompiledBondGraph& operator=(const CompiledBondGraph&) = delete;

  const std::shared_ptr<const Plan>& plan() const;

  const BondGraph& graph() const;
  const std::vector<EffortSetter>& causality() const;
  // The path taken and why. On the eliminated path graph() is the graph as compiled: each
  // eliminated element a null source (Se 0 for an I, Sf 0 for a C) on its own bond, the element it
  // was reflected onto with the total inertance or capacitance and the combined initial momentum
  // (displacement); evaluate() still gives the eliminated bond's effort (flow) and every other
  // variable of the graph as given.
  const CompileReport& report() const;
  std::size_t operation_count() const;      // operations evaluate() runs (every effort and flow)
  std::size_t rhs_operation_count() const;  // operations rhs() runs (scalings folded into sums)

  // States: I momenta, C displacements and FI values in element order, then the energy states.
  std::size_t state_size() const override;
  std::vector<std::string> state_names() const override;
  double atol_scale(std::size_t index) const override;
  std::size_t state_index(const std::string& element_name) const;  // throws InputError
  std::vector<double> initial_state() const;
  std::optional<std::size_t> supplied_energy_index() const;
  std::optional<std::size_t> dissipated_energy_index() const;

  std::size_t input_index(const std::string& name) const;  // throws InputError
  void set_input(std::size_t index, double value);
  // Every input at once, in graph().inputs() order: one pass over the input signals, where
  // set_input takes one per input (a graph with many inputs sets them all at every evaluation).
  void set_inputs(std::span<const double> values);
  double input(std::size_t index) const;

  void rhs(double t, std::span<const double> x, std::span<double> xdot) override;
  bool has_jacobian() const override { return true; }
  // Forward-mode differentiation through the plan, one direction per state.
  void jacobian(double t, std::span<const double> x, std::span<double> jac) override;

  // Evaluates every effort and flow at (t, x); the accessors below then read them.
  void evaluate(double t, std::span<const double> x);
  std::size_t bond_index(const std::string& name) const;  // throws InputError
  double effort(std::size_t bond) const;
  double flow(std::size_t bond) const;
  double supplied_power() const;    // W: sum of power delivered by the sources (after evaluate)
  double dissipated_power() const;  // W: sum of power taken by the resistors (after evaluate)
  // J: sum of p^2/2I, q^2/2C and each nonlinear C's stored energy (CapacitorLaw).
  double stored_energy(std::span<const double> x) const;

  // A reduced evaluation for callers that read a few flows often (a trajectory's velocities at
  // every sample): only the operations those flows depend on. After evaluate_flows(probe, t, x),
  // flow(b) for each of `bonds` is what evaluate(t, x) gives, bit for bit; other efforts and flows
  // are unspecified until the next evaluate(). A probe is immutable and serves every instance of
  // the plan it was made from.
  struct FlowProbe;  // defined in src/plan.hpp
  std::shared_ptr<const FlowProbe> flow_probe(std::span<const std::size_t> bonds) const;
  static std::size_t operation_count(const FlowProbe& probe);
  void evaluate_flows(const FlowProbe& probe, double t, std::span<const double> x);
  // The same, with the flows of the probe's bonds, in the order flow_probe was given them, written
  // to `flows` (its size: the number of bonds), for callers that read them at every step.
  void evaluate_flows(const FlowProbe& probe, double t, std::span<const double> x, std::span<double> flows);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The report of a compiled plan: which of CompiledBondGraph and BondGraphDae runs it.
const CompileReport& compile_report(const CompiledBondGraph::Plan& plan);

// A graph on the DAE path (CompileReport::Path::dae), or any graph without eliminations, as
// F(t, y, y') = 0 for an IdaIntegrator: y = [states of CompiledBondGraph (energy states included),
// algebraic variables], with F = y' - f(t, y) on the states and, on the algebraic variables, each
// one's residual:
//   derivative storage  z - s * I * d/dt f (an I's effort from its flow; a C's flow from its effort,
//                       with its capacitance), d/dt f = (df/dx) x' along the states
//   torn resistor       z - the flow the rest of the graph gives its bond
// The Jacobian dF/dy + cj dF/dy' comes from the plan on dual numbers; the storage's variable is
// a linear function of the states (compile checks), so it is exact. Not thread-safe (one per
// integrator); instances on one plan may run on different threads.
class BondGraphDae : public DaeSystem {
 public:
  explicit BondGraphDae(BondGraph graph, CompileOptions options = {});
  // Throws InputError for a plan on the eliminated path (run it as a CompiledBondGraph).
  explicit BondGraphDae(std::shared_ptr<const CompiledBondGraph::Plan> plan);
  ~BondGraphDae() override;
  BondGraphDae(const BondGraphDae&) = delete;
  BondGraphDae& operator=(const BondGraphDae&) = delete;

  const CompileReport& report() const;
  const BondGraph& graph() const;
  // Indexed like graph().bonds(); storage in derivative causality sets its bond's effort (I) or
  // flow (C), as the equation it keeps does.
  const std::vector<EffortSetter>& causality() const;

  std::size_t state_size() const override;
  std::vector<bool> differential() const override;
  // The states' names, then "<element>.effort" or "<element>.flow" for each algebraic variable.
  std::vector<std::string> state_names() const override;
  double atol_scale(std::size_t index) const override;
  std::size_t state_index(const std::string& name) const;  // throws InputError
  // The initial states and zero algebraic variables and derivatives: IdaIntegrator makes them
  // consistent (IDACalcIC).
  std::vector<double> initial_state() const;
  std::vector<double> initial_derivative_guess() const;
  std::optional<std::size_t> supplied_energy_index() const;
  std::optional<std::size_t> dissipated_energy_index() const;

  std::size_t input_index(const std::string& name) const;  // throws InputError
  void set_input(std::size_t index, double value);

  void residual(double t, std::span<const double> y, std::span<const double> yp, std::span<double> r) override;
  bool has_jacobian() const override { return true; }
  void jacobian(double t, double cj, std::span<const double> y, std::span<const double> yp,
                std::span<double> jac) override;

  // Every effort and flow at (t, y), y consistent; the accessors below then read them.
  void evaluate(double t, std::span<const double> y);
  std::size_t bond_index(const std::string& name) const;  // throws InputError
  double effort(std::size_t bond) const;
  double flow(std::size_t bond) const;
  double supplied_power() const;    // W (after evaluate)
  double dissipated_power() const;  // W (after evaluate)
  // J: every storage element's energy, those in derivative causality included (after evaluate).
  double stored_energy(std::span<const double> y) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The exchange format (docs/bondgraph-format.md). Loading validates everything and throws
// InputError naming the element, bond or field at fault.
BondGraph bond_graph_from_json(const nlohmann::json& j);
// Saves the graph; with a causality (same indexing as bonds) each bond also carries it, and the
// file lists the states.
nlohmann::json to_json(const BondGraph& g, const std::vector<EffortSetter>* causality = nullptr);
nlohmann::json to_json(const CompiledBondGraph& compiled);

}  // namespace twomr::sim
