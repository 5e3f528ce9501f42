// A bond graph run from a spec (bond_graph_run.hpp): the spec's reader, the sample clock, and the
// run on CVODE (explicit and eliminated paths) or IDA (DAE path).
//
// The clock. Inputs change only at their own times; there the integrator is stopped exactly,
// the inputs set, and it restarts. Samples are dense output between those stops (CVODE's and IDA's
// interpolating polynomials), so the steps depend on the input changes and the end alone, never on
// sample_dt. A sample at an input's change time already sees the new value (an input is
// right-continuous: each value holds from its time on).
#include "twomr/scenario/bond_graph_run.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>

#include "twomr/core/format.hpp"
#include "twomr/core/json_reader.hpp"
#include "twomr/ode/ida_integrator.hpp"
#include "twomr/scenario/json.hpp"

namespace twomr::sim {

using nlohmann::json;

namespace {

const std::vector<std::string>& solver_names() {
  static const std::vector<std::string> names{"auto", "cvode", "ida"};
  return names;
}

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

BondGraphInput parse_input(const JsonValue& value, const std::string& name) {
  BondGraphInput input{name, {}};
  if (value.json().is_number()) {
    input.changes.emplace_back(0.0, value.number());
    return input;
  }
  if (!value.json().is_array()) {
    value.fail("must be a number (held from t = 0) or an array of [t, value] pairs, not " +
               describe_json_type(value.json()));
  }
  for (const JsonValue& change : value.elements("[t, value] pairs")) {
    const std::vector<JsonValue> pair = change.elements("numbers", 2);
    const double t = pair[0].at_least(0.0);
    if (!input.changes.empty() && !(t > input.changes.back().first)) {
      pair[0].fail("must come after the previous change's time " + format_number(input.changes.back().first) +
                   " s: the times of an input's changes increase");
    }
    input.changes.emplace_back(t, pair[1].number());
  }
  return input;
}

BondGraphOutput parse_output(const JsonValue& value, const BondGraph& graph) {
  JsonReader reader(value);
  BondGraphOutput out;
  int given = 0;
  for (const auto& [key, kind] : {std::pair{"state", BondGraphOutput::Kind::state},
                                  std::pair{"effort", BondGraphOutput::Kind::effort},
                                  std::pair{"flow", BondGraphOutput::Kind::flow}}) {
    if (auto name = reader.find(key)) {
      ++given;
      out.kind = kind;
      out.name = name->nonempty_string();
      if (kind != BondGraphOutput::Kind::state && !graph.bond_index(out.name)) {
        std::vector<std::string> bonds;
        for (const Bond& b : graph.bonds()) bonds.push_back(b.name);
        throw InputError(name->path(), unknown_name_message("bond", out.name, bonds));
      }
      out.label = kind == BondGraphOutput::Kind::state ? out.name : out.name + "." + key;
    }
  }
  reader.finish();
  if (given != 1) {
    value.fail("must name exactly one of state, effort or flow: {\"state\": ELEMENT}, {\"effort\": BOND} or "
               "{\"flow\": BOND}");
  }
  return out;
}

}  // namespace

std::string to_string(BondGraphSolver solver) { return solver_names()[static_cast<std::size_t>(solver)]; }

std::vector<BondGraphInput> parse_bond_graph_inputs(const json& j, const BondGraph& graph, const std::string& path) {
  JsonReader reader(j, path, "inputs");
  std::vector<BondGraphInput> inputs;
  for (const auto& [name, value] : j.items()) {
    const std::string field = reader.field(name);
    if (std::find(graph.inputs().begin(), graph.inputs().end(), name) == graph.inputs().end()) {
      const std::string message =
          graph.inputs().empty() ? "graph '" + graph.name() + "' declares no inputs, so it has no input '" + name + "'"
                                 : unknown_name_message("input", name, graph.inputs());
      throw InputError(field, message);
    }
    inputs.push_back(parse_input(JsonValue(value, field), name));
  }
  return inputs;
}

BondGraphRunSpec parse_bond_graph_run(const json& j, const std::string& path) {
  JsonReader reader(j, path, "bond-graph run");
  BondGraphRunSpec spec;
  const JsonValue graph = reader.required("graph");
  try {
    spec.graph = bond_graph_from_json(graph.json());
  } catch (const InputError& e) {
    throw e.within(graph.path());
  }
  if (auto inputs = reader.find("inputs")) spec.inputs = parse_bond_graph_inputs(inputs->json(), spec.graph, inputs->path());
  spec.duration_s = reader.required("duration").positive();
  if (auto dt = reader.find("sample_dt")) spec.sample_dt_s = dt->positive();
  if (auto solver = reader.find("solver")) {
    // solver.method is this run's own; the rest is a simulation's solver object.
    json options = solver->json();
    if (options.is_object() && options.contains("method")) {
      const JsonValue method(options.at("method"), join(solver->path(), "method"));
      spec.method = static_cast<BondGraphSolver>(method.one_of(solver_names(), "solver method"));
      options.erase("method");
    }
    spec.solver = parse_solver(options, solver->path());
  }
  if (auto outputs = reader.find("outputs")) {
    spec.outputs_given = true;
    for (const JsonValue& output : outputs->elements("outputs")) spec.outputs.push_back(parse_output(output, spec.graph));
    if (spec.outputs.empty()) outputs->fail("must name at least one output (leave it out for every one)");
  }
  reader.finish();
  return spec;
}

std::vector<double> bond_graph_sample_times(double duration_s, double sample_dt_s) {
  // Within round-off of a sample boundary is that boundary, as for simulations.
  const double last = std::floor(duration_s / sample_dt_s + 1e-9);
  if (!(last < 1e9)) throw std::invalid_argument("bond_graph_sample_times: too many samples");
  std::vector<double> t;
  t.reserve(static_cast<std::size_t>(last) + 2);
  for (std::size_t k = 0; k <= static_cast<std::size_t>(last); ++k) {
    t.push_back(std::min(static_cast<double>(k) * sample_dt_s, duration_s));
  }
  if (t.back() < duration_s && duration_s - t.back() > 1e-9 * sample_dt_s) t.push_back(duration_s);
  return t;
}

json to_json(const BondGraphRunResult& r) {
  json causality = json::array();
  for (const auto& c : r.causality) causality.push_back({{"bond", c.bond}, {"effort_by", c.effort_by}, {"flow_by", c.flow_by}});
  json outputs = json::array();
  for (const auto& s : r.outputs) outputs.push_back({{"name", s.name}, {"values", s.values}});
  return {
      {"name", r.name},
      {"path", to_string(r.report.path)},
      {"solver", to_string(r.solver)},
      {"report", to_json(r.report)},
      {"states", r.states},
      {"causality", std::move(causality)},
      {"t", r.t},
      {"outputs", std::move(outputs)},
      {"energy",
       {{"supplied_J", r.supplied_J}, {"dissipated_J", r.dissipated_J}, {"stored_J", r.stored_J}, {"residual_J", r.residual_J}}},
      {"stats",
       {{"steps", r.stats.steps},
        {"residual_evals", r.stats.rhs_evals},
        {"jacobian_evals", r.stats.jacobian_evals},
        {"nonlinear_iters", r.stats.nonlinear_iters},
        {"error_test_fails", r.stats.error_test_fails},
        {"restarts", r.stats.reinits}}},
  };
}

// ---- The run. ----

struct BondGraphRun::Impl {
  BondGraphRunSpec spec;
  std::vector<double> sample_t;
  // One of the two, by the path taken and the spec's solver.
  std::unique_ptr<CompiledBondGraph> ode;
  std::unique_ptr<BondGraphDae> dae;
  std::vector<std::string> state_names;
  struct Resolved {
    BondGraphOutput::Kind kind;
    std::size_t index;  // state or bond
  };
  std::vector<Resolved> resolved;
  std::vector<std::size_t> input_index;  // per spec input
  std::size_t supplied = 0, dissipated = 0;

  BondGraphSolver solver() const { return ode ? BondGraphSolver::cvode : BondGraphSolver::ida; }
  const CompileReport& report() const { return ode ? ode->report() : dae->report(); }

  void compile() {
    CompileOptions options;
    options.track_energy = true;
    if (spec.method == BondGraphSolver::ida) options.eliminate_dependent_storage = false;
    std::shared_ptr<const CompiledBondGraph::Plan> plan;
    try {
      plan = CompiledBondGraph::compile(spec.graph, options);
    } catch (const InputError& e) {
      throw e.within("graph");
    }
    const CompileReport& r = compile_report(*plan);
    if (spec.method == BondGraphSolver::ida || r.path == CompileReport::Path::dae) {
      if (spec.method == BondGraphSolver::cvode) {
        throw InputError("solver.method", "solver.method 'cvode' integrates explicit ODEs only, and graph '" +
                                              spec.graph.name() + "' takes the DAE path (" + r.reason +
                                              "): use 'ida' or 'auto'");
      }
      dae = std::make_unique<BondGraphDae>(plan);
      state_names = dae->state_names();
      supplied = *dae->supplied_energy_index();
      dissipated = *dae->dissipated_energy_index();
    } else {
      ode = std::make_unique<CompiledBondGraph>(plan);
      state_names = ode->state_names();
      supplied = *ode->supplied_energy_index();
      dissipated = *ode->dissipated_energy_index();
    }
  }

  // A state output names a state of the integrated system; an eliminated element has none.
  std::size_t resolve_state(const std::string& name, const std::string& field) const {
    auto it = std::find(state_names.begin(), state_names.end(), name);
    if (it != state_names.end()) return static_cast<std::size_t>(it - state_names.begin());
    for (const CompileReport::Elimination& e : report().eliminations) {
      if (e.element != name) continue;
      throw InputError(field, "'" + name + "' has no state of its own: it is in derivative causality, eliminated onto '" +
                                  e.onto + "' (ratio " + format_number(e.ratio) +
                                  "); ask for its bond's effort or flow, or for the state of '" + e.onto + "'");
    }
    throw InputError(field, unknown_name_message("state", name, state_names));
  }

  void resolve() {
    if (!spec.outputs_given) {
      for (const std::string& name : state_names) spec.outputs.push_back({BondGraphOutput::Kind::state, name, name});
      for (const Bond& b : spec.graph.bonds()) {
        spec.outputs.push_back({BondGraphOutput::Kind::effort, b.name, b.name + ".effort"});
        spec.outputs.push_back({BondGraphOutput::Kind::flow, b.name, b.name + ".flow"});
      }
    }
    for (std::size_t i = 0; i < spec.outputs.size(); ++i) {
      const BondGraphOutput& o = spec.outputs[i];
      if (o.kind == BondGraphOutput::Kind::state) {
        resolved.push_back({o.kind, resolve_state(o.name, "outputs[" + std::to_string(i) + "].state")});
      } else {
        resolved.push_back({o.kind, *spec.graph.bond_index(o.name)});
      }
    }
    for (const BondGraphInput& input : spec.inputs) {
      input_index.push_back(ode ? ode->input_index(input.name) : dae->input_index(input.name));
    }
  }

  // The inputs' values from time t on.
  void set_inputs(double t) {
    for (std::size_t i = 0; i < spec.inputs.size(); ++i) {
      double value = 0;
      for (const auto& [t_change, v] : spec.inputs[i].changes) {
        if (t_change > t) break;
        value = v;
      }
      if (ode) {
        ode->set_input(input_index[i], value);
      } else {
        dae->set_input(input_index[i], value);
      }
    }
  }

  // The times in (0, duration) where an input changes, in order.
  std::vector<double> stops() const {
    std::set<double> times;
    for (const BondGraphInput& input : spec.inputs) {
      for (const auto& change : input.changes) {
        if (change.first > 0 && change.first < spec.duration_s) times.insert(change.first);
      }
    }
    return {times.begin(), times.end()};
  }

  void record(BondGraphRunResult& r, double t, std::span<const double> x) {
    if (ode) {
      ode->evaluate(t, x);
    } else {
      dae->evaluate(t, x);
    }
    r.t.push_back(t);
    for (std::size_t i = 0; i < resolved.size(); ++i) {
      const Resolved& o = resolved[i];
      double v = 0;
      switch (o.kind) {
        case BondGraphOutput::Kind::state: v = x[o.index]; break;
        case BondGraphOutput::Kind::effort: v = ode ? ode->effort(o.index) : dae->effort(o.index); break;
        case BondGraphOutput::Kind::flow: v = ode ? ode->flow(o.index) : dae->flow(o.index); break;
      }
      r.outputs[i].values.push_back(v);
    }
    const double stored = ode ? ode->stored_energy(x) : dae->stored_energy(x);
    r.supplied_J.push_back(x[supplied]);
    r.dissipated_J.push_back(x[dissipated]);
    r.stored_J.push_back(stored);
    r.residual_J.push_back(r.stored_J.front() + x[supplied] - x[dissipated] - stored);
  }

  // Integrates through the samples, stopping and restarting at every input change.
  template <class Advance, class Restart, class State>
  void run(BondGraphRunResult& r, Advance advance, Restart restart, State state) {
    const std::vector<double> changes = stops();
    std::size_t next_change = 0;
    auto segment_end = [&] { return next_change < changes.size() ? changes[next_change] : spec.duration_s; };
    record(r, 0.0, state());
    for (std::size_t k = 1; k < sample_t.size(); ++k) {
      const double t = sample_t[k];
      while (next_change < changes.size() && changes[next_change] <= t) {
        const double at = changes[next_change];
        advance(at, at);
        ++next_change;
        set_inputs(at);
        restart(segment_end());
      }
      advance(t, segment_end());
      record(r, t, state());
    }
  }
};

BondGraphRun::BondGraphRun(BondGraphRunSpec spec) : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.spec = std::move(spec);
  if (!(std::isfinite(w.spec.duration_s) && w.spec.duration_s > 0)) throw InputError("duration", "duration must be finite and > 0");
  if (!(std::isfinite(w.spec.sample_dt_s) && w.spec.sample_dt_s > 0)) {
    throw InputError("sample_dt", "sample_dt must be finite and > 0");
  }
  if (w.spec.duration_s / w.spec.sample_dt_s > 1e9) {
    throw InputError("sample_dt", "sample_dt " + format_number(w.spec.sample_dt_s) + " s over a duration of " +
                                      format_number(w.spec.duration_s) + " s would take more than 1e9 samples");
  }
  try {
    ValidSolverOptions::check(w.spec.solver);
  } catch (const InputError& e) {
    throw e.within("solver");
  }
  w.compile();
  w.resolve();
  w.sample_t = bond_graph_sample_times(w.spec.duration_s, w.spec.sample_dt_s);
}

BondGraphRun::~BondGraphRun() = default;

const CompileReport& BondGraphRun::report() const { return impl_->report(); }
BondGraphSolver BondGraphRun::solver() const { return impl_->solver(); }
std::size_t BondGraphRun::sample_count() const { return impl_->sample_t.size(); }
std::size_t BondGraphRun::output_count() const { return impl_->resolved.size(); }

BondGraphRunResult BondGraphRun::run() {
  Impl& w = *impl_;
  BondGraphRunResult r;
  r.name = w.spec.graph.name();
  r.report = w.report();
  r.solver = w.solver();
  r.states = w.state_names;
  const std::vector<EffortSetter>& causality = w.ode ? w.ode->causality() : w.dae->causality();
  for (std::size_t b = 0; b < w.spec.graph.bonds().size(); ++b) {
    const Bond& bond = w.spec.graph.bonds()[b];
    const bool from = causality[b] == EffortSetter::from;
    r.causality.push_back({bond.name, from ? bond.from : bond.to, from ? bond.to : bond.from});
  }
  for (const BondGraphOutput& o : w.spec.outputs) r.outputs.push_back({o.label, {}});
  for (auto& s : r.outputs) s.values.reserve(w.sample_t.size());
  r.t.reserve(w.sample_t.size());
  w.set_inputs(0.0);
  const double first_stop = w.stops().empty() ? w.spec.duration_s : w.stops().front();
  if (w.ode) {
    Integrator integrator(*w.ode, 0.0, w.ode->initial_state(), w.spec.solver);
    w.run(
        r,
        [&](double t, double stop) {
          integrator.reset_step_budget();
          integrator.interpolate_to(t, stop, stop);
        },
        [&](double) { integrator.reinit(); }, [&] { return integrator.x(); });
    r.stats = integrator.stats();
  } else {
    IdaIntegrator integrator(*w.dae, 0.0, w.dae->initial_state(), w.dae->initial_derivative_guess(), w.spec.solver,
                             first_stop);
    w.run(
        r, [&](double t, double stop) { integrator.interpolate_to(t, stop, stop); },
        [&](double next_stop) { integrator.reinit(next_stop); }, [&] { return integrator.y(); });
    r.stats = integrator.stats();
  }
  return r;
}

}  // namespace twomr::sim
