// Causality with exact elimination of dependent storage, then compilation (Plan::build).
//
// A storage element in derivative causality has no state of its own: a rigid chain (junctions
// sharing its variable, constant TF and GY) fixes its flow (I) or effort (C) as ratio times another
// storage element's. Its energy is then that of the other element with ratio^2 times its parameter
// added (the paper's wheel inertia reflected through the gear onto the motor shaft), and the
// generalized momentum (displacement) of the pair is the other's plus ratio times its own. The
// graph is compiled with the element replaced by a null source on its bond, which changes no flow
// of the chain, and the other element given the total parameter. The eliminated element's true
// effort (flow), ratio * parameter * d(other's variable)/dt, is what evaluate() feeds back
// through the chain in a second pass.
//
// The reduction is exact only if the null source's value reaches the dynamics through the chain
// alone: linearly, into the derivative of the element it is reflected onto, with the coefficient
// power conservation along the chain gives. The compiled plan is checked for exactly that;
// anything else is refused with the original causality error.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

std::string quoted_list(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "'" : ", '") + n + "'";
  return out;
}

// The assignment's message says what is in derivative causality, then what would make the graph
// solvable; why the compiler could not eliminate it goes between the two.
[[noreturn]] void refuse(const CausalityError& original, const std::string& why) {
  std::string message = original.what();
  const std::string remedy = " To make the graph solvable:";
  const std::size_t at = message.find(remedy);
  message.insert(at == std::string::npos ? message.size() : at, " It cannot be eliminated: " + why + ".");
  throw CausalityError(original.kind(), original.elements(), original.junction(), message);
}

struct Chain {
  std::size_t onto = 0;
  double ratio = 1;
  std::vector<std::string> through;
};

// Follows the causal chain that fixes element d's variable (its flow for an I, its effort for a C)
// back to the storage element it comes from. Returns the reason when it is not a rigid chain.
std::pair<std::optional<Chain>, std::string> follow(const BondGraph& g, const std::vector<EffortSetter>& causality,
                                                    const std::vector<bool>& null_source, std::size_t d) {
  const auto& elements = g.elements();
  auto index = [&](const std::string& name) { return *g.element_index(name); };
  auto other_end = [&](std::size_t b, std::size_t k) {
    const std::size_t from = index(g.bonds()[b].from);
    return from == k ? index(g.bonds()[b].to) : from;
  };
  auto sets_effort = [&](std::size_t b, std::size_t k) {
    return (causality[b] == EffortSetter::to) == (g.bonds()[b].to == elements[k].name);
  };
  Chain chain;
  // The variable followed, on bond b; d is already the stand-in (Se for an I, Sf for a C).
  bool flow = elements[d].kind == ElementKind::Se;
  std::size_t b = g.bonds_of(d).front();
  std::size_t k = other_end(b, d);
  for (std::size_t guard = 0; guard <= elements.size(); ++guard) {
    const Element& e = elements[k];
    if (!null_source[k] && ((e.kind == ElementKind::I && flow) || (e.kind == ElementKind::C && !flow))) {
      chain.onto = k;
      return {chain, ""};
    }
    switch (e.kind) {
      case ElementKind::Zero:
      case ElementKind::One: {
        if ((e.kind == ElementKind::One) != flow) {
          return {std::nullopt, std::string("its ") + (flow ? "flow" : "effort") + " is a sum of several at " +
                                    to_string(e.kind) + "-junction '" + e.name + "', not one storage element's"};
        }
        // The bond that brings the shared variable into the junction.
        std::optional<std::size_t> decider;
        for (std::size_t a : g.bonds_of(k)) {
          if (sets_effort(a, k) == flow) decider = a;
        }
        if (!decider || *decider == b) return {std::nullopt, "junction '" + e.name + "' has no single decider"};
        chain.through.push_back(e.name);
        b = *decider;
        k = other_end(b, k);
        break;
      }
      case ElementKind::TF:
      case ElementKind::GY: {
        const auto& attached = g.bonds_of(k);
        const bool at_in = g.bonds()[b].to == e.name;
        const std::size_t next = attached[0] == b ? attached[1] : attached[0];
        const double n = e.value;
        if (e.kind == ElementKind::TF) {
          // e_in = n e_out, f_out = n f_in: seen from the side we came in by.
          chain.ratio *= (at_in == flow) ? 1.0 / n : n;
        } else {
          // e_in = r f_out, e_out = r f_in: flow on one side is effort on the other over r.
          chain.ratio *= flow ? 1.0 / n : n;
          flow = !flow;
        }
        chain.through.push_back(e.name);
        b = next;
        k = other_end(b, k);
        break;
      }
      default:
        if (null_source[k]) {
          return {std::nullopt, "it is tied to '" + e.name + "', itself in derivative causality"};
        }
        return {std::nullopt, std::string("its ") + (flow ? "flow" : "effort") + " is fixed by " + to_string(e.kind) +
                                  " '" + e.name + "', not by a storage element through constant two-ports"};
    }
  }
  return {std::nullopt, "the chain that fixes it does not end"};
}

// The graph with the elements marked in `replace` turned into null sources on their bonds, and
// `scaled` parameters and initial values for the elements they are reflected onto.
BondGraph rebuilt(const BondGraph& g, const std::vector<bool>& replace, const std::vector<double>& value,
                  const std::vector<double>& initial) {
  BondGraph out(g.name());
  for (const auto& in : g.inputs()) out.add_input(in);
  for (std::size_t k = 0; k < g.elements().size(); ++k) {
    Element e = g.elements()[k];
    if (replace[k]) {
      e.kind = e.kind == ElementKind::I ? ElementKind::Se : ElementKind::Sf;
      e.value = 0;
      e.initial = 0;
    } else {
      e.value = value[k];
      e.initial = initial[k];
    }
    out.add(std::move(e));
  }
  for (const Bond& b : g.bonds()) out.bond(b.name, b.from, b.to);
  return out;
}

}  // namespace

std::string to_string(CompileReport::Path path) {
  switch (path) {
    case CompileReport::Path::explicit_ode: return "explicit";
    case CompileReport::Path::eliminated: return "eliminated";
    case CompileReport::Path::dae: return "dae";
  }
  return "?";
}

nlohmann::json to_json(const CompileReport& report) {
  nlohmann::json j;
  j["path"] = to_string(report.path);
  j["reason"] = report.reason;
  nlohmann::json eliminations = nlohmann::json::array();
  for (const auto& e : report.eliminations) {
    eliminations.push_back({{"element", e.element},
                            {"onto", e.onto},
                            {"through", e.through},
                            {"ratio", e.ratio},
                            {"reflected", e.reflected},
                            {"total", e.total}});
  }
  j["eliminations"] = std::move(eliminations);
  nlohmann::json algebraic = nlohmann::json::array();
  for (const auto& a : report.algebraic) {
    algebraic.push_back({{"element", a.element},
                         {"variable", a.variable},
                         {"cause", a.cause},
                         {"loop", a.loop},
                         {"junction", a.junction}});
  }
  j["algebraic"] = std::move(algebraic);
  return j;
}

void CompiledBondGraph::Plan::build(BondGraph given) {
  std::optional<CausalityError> original;
  try {
    causality = assign_causality(given);
  } catch (const CausalityError& e) {
    if (e.kind() == CausalityError::Kind::conflict) throw;
    original = e;
  }
  if (original) {
    // Elimination reflects capacitances and the DAE path differentiates linear storage: neither
    // carries a nonlinear capacitor law, so such graphs run on the explicit path only.
    for (const Element& e : given.elements()) {
      if (e.kind == ElementKind::C && !e.capacitor_law.is_linear()) {
        throw CausalityError(original->kind(), original->elements(), original->junction(),
                             std::string(original->what()) + " (the graph has the nonlinear capacitor '" + e.name +
                                 "': a graph with one compiles only when every storage element takes integral "
                                 "causality)");
      }
    }
  }
  if (!original) {
    graph = std::move(given);
    report.path = CompileReport::Path::explicit_ode;
    report.reason = "every storage element takes integral causality";
    compile();
    return;
  }
  // Elimination keeps the explicit integrator and one state per independent storage element: it
  // comes first where it applies, the DAE where it does not. Each is tried on a plan of its own.
  if (original->kind() == CausalityError::Kind::derivative && options.eliminate_dependent_storage) {
    Plan eliminated_plan;
    eliminated_plan.options = options;
    try {
      eliminated_plan.eliminate(given, *original);
      *this = std::move(eliminated_plan);
      return;
    } catch (const CausalityError& refusal) {
      Plan dae;
      dae.options = options;
      try {
        dae.formulate_dae(given, *original);
      } catch (const CausalityError&) {
        throw refusal;
      }
      std::string why = refusal.what();
      const std::size_t at = why.find(" It cannot be eliminated: ");
      const std::size_t end = why.find(" To make the graph solvable:");
      const std::size_t from = at + std::string(" It cannot be eliminated: ").size();
      if (at != std::string::npos) why = why.substr(from, end == std::string::npos ? std::string::npos : end - from);
      if (!why.empty() && why.back() == '.') why.pop_back();
      dae.report.reason += "; not eliminated: " + why;
      *this = std::move(dae);
      return;
    }
  }
  formulate_dae(given, *original);
}

void CompiledBondGraph::Plan::eliminate(const BondGraph& given, const CausalityError& original_error) {
  const std::optional<CausalityError> original = original_error;

  // Replace the elements in derivative causality one at a time, as the assignment finds them.
  const auto& elements = given.elements();
  const std::size_t n = elements.size();
  std::vector<bool> replace(n, false);
  std::vector<double> value(n), initial(n);
  for (std::size_t k = 0; k < n; ++k) {
    value[k] = elements[k].value;
    initial[k] = elements[k].initial;
  }
  std::vector<std::size_t> order;  // eliminated elements, in the order found
  BondGraph reduced = given;
  CausalityError current = *original;
  for (;;) {
    const std::size_t d = *given.element_index(current.elements().front());
    if (replace[d]) refuse(*original, "'" + elements[d].name + "' stays in derivative causality");
    for (const Element& e : elements) {
      const bool modulated = e.kind == ElementKind::MSe || e.kind == ElementKind::MSf ||
                             e.kind == ElementKind::MTF || e.kind == ElementKind::MGY;
      if (modulated && e.signal.source == Signal::Source::state && e.signal.name == elements[d].name) {
        refuse(*original, "'" + e.name + "' reads the state of '" + elements[d].name + "'");
      }
    }
    replace[d] = true;
    order.push_back(d);
    reduced = rebuilt(given, replace, value, initial);
    try {
      causality = assign_causality(reduced);
      break;
    } catch (const CausalityError& e) {
      if (e.kind() != CausalityError::Kind::derivative) {
        refuse(*original, std::string("without it the graph is still refused: ") + e.what());
      }
      current = e;
    }
  }

  // Each eliminated element's chain, on the reduced graph's causality; the reflections add up on
  // the element they reach.
  struct Found {
    std::size_t element;
    Chain chain;
  };
  std::vector<Found> found;
  for (std::size_t d : order) {
    auto [chain, why] = follow(reduced, causality, replace, d);
    if (!chain) refuse(*original, "'" + elements[d].name + "': " + why);
    value[chain->onto] += chain->ratio * chain->ratio * elements[d].value;
    initial[chain->onto] += chain->ratio * elements[d].initial;
    found.push_back({d, *chain});
  }
  graph = rebuilt(given, replace, value, initial);
  null_source = replace;
  report.path = CompileReport::Path::eliminated;
  std::vector<std::string> names;
  for (std::size_t d : order) names.push_back(elements[d].name);
  report.reason = "storage in derivative causality (" + quoted_list(names) +
                  ") is tied to other storage by rigid chains of junctions and constant two-ports: eliminated "
                  "exactly, its inertance or capacitance reflected onto that storage";
  compile();

  // The null sources' slots must reach the dynamics only through their chains (see the top).
  std::vector<std::int64_t> state_of(n, -1);
  for (std::size_t i = 0; i < dynamic_states; ++i) state_of[state_element[i]] = static_cast<std::int64_t>(i);
  std::vector<double> values(slot_count, 0.0), xdot(state_names.size(), 0.0), x(state_names.size(), 0.0);
  for (const HoistedConstant& c : hoisted_constants) values[c.slot] = c.value;
  for (const HoistedSignal& s : hoisted_signals) values[s.slot] = signal_value(s, 0.0);
  for (const Found& f : found) {
    const std::size_t d = f.element;
    const std::size_t b = graph.bonds_of(d).front();
    const bool inertia = elements[d].kind == ElementKind::I;
    const std::uint32_t slot = inertia ? effort_slot[b] : flow_slot[b];
    const auto state = static_cast<std::uint32_t>(state_of[f.chain.onto]);
    std::vector<bool> depends(slot_count, false);
    depends[slot] = true;
    auto reads_dependent = [&](std::uint32_t s) { return depends[s]; };
    for (const Operation& op : ops) {
      bool linear_read = false, other_read = false;
      switch (op.code) {
        case Code::constant: case Code::state: break;
        case Code::scale: linear_read = reads_dependent(op.a); break;
        // A modulus makes the coefficient depend on the state, which no constant reflection is.
        case Code::mul: case Code::div: other_read = reads_dependent(op.a) || reads_dependent(op.m); break;
        case Code::law: other_read = reads_dependent(op.a); break;
        case Code::signal: other_read = op.source == Source::slot && reads_dependent(op.a); break;
        case Code::sum:
          for (std::uint32_t t = op.begin; t < op.end; ++t) linear_read = linear_read || reads_dependent(terms[t].slot);
          break;
      }
      if (other_read) {
        refuse(*original, "the " + std::string(inertia ? "effort" : "flow") + " of '" + elements[d].name +
                              "' would reach a resistor law, a modulated two-port or a signal, which a "
                              "reflection cannot carry");
      }
      if (linear_read) depends[op.out] = true;
    }
    for (const Derivative& dv : derivatives) {
      if (depends[dv.slot] && dv.state != state) {
        refuse(*original, "the " + std::string(inertia ? "effort" : "flow") + " of '" + elements[d].name +
                              "' would reach the state of '" + state_names[dv.state] + "' besides that of '" +
                              elements[f.chain.onto].name + "'");
      }
    }
    for (const auto* list : {&supplied, &dissipated}) {
      for (const PowerTerm& p : *list) {
        if (depends[p.effort_slot] || depends[p.flow_slot]) {
          refuse(*original, "the " + std::string(inertia ? "effort" : "flow") + " of '" + elements[d].name +
                                "' would change the power of a source or resistor");
        }
      }
    }
    // The coefficient from the stand-in's value to the derivative it reaches: -s * ratio, s the
    // eliminated element's bond sign, is what makes the reflected parameter exact.
    const double s = graph.bonds()[b].to == elements[d].name ? 1.0 : -1.0;
    double supplied_power = 0, dissipated_power = 0;
    values[slot] = 0.0;
    run<double>(full, 0.0, x.data(), values.data(), xdot.data(), supplied_power, dissipated_power);
    const double base = xdot[state];
    values[slot] = 1.0;
    run<double>(full, 0.0, x.data(), values.data(), xdot.data(), supplied_power, dissipated_power);
    values[slot] = 0.0;
    const double coefficient = xdot[state] - base;
    const double expected = -s * f.chain.ratio;
    if (!(std::abs(coefficient - expected) <= 1e-12 * std::max(1.0, std::abs(expected)))) {
      refuse(*original, "'" + elements[d].name + "' reaches '" + elements[f.chain.onto].name +
                            "' through more than its chain (a loop)");
    }
    const double total = value[f.chain.onto];
    Eliminated e;
    e.slot = slot;
    e.report_slot = static_cast<std::uint32_t>(slot_count++);
    e.state = state;
    e.gain = s * elements[d].value * f.chain.ratio / total;
    (inertia ? effort_slot : flow_slot)[b] = e.report_slot;
    eliminated.push_back(e);
    report.eliminations.push_back({elements[d].name, elements[f.chain.onto].name, f.chain.through, f.chain.ratio,
                                   f.chain.ratio * f.chain.ratio * elements[d].value, total});
  }
}

}  // namespace twomr::sim
