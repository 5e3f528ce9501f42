// The bond-graph exchange format (docs/bondgraph-format.md).
#include <string>
#include <utility>
#include <vector>

#include "bond_graph_internal.hpp"
#include "plan.hpp"
#include "twomr/bondgraph/bond_graph.hpp"
#include "twomr/core/json_reader.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

// Signal sources and functions, resistor laws and element kinds by the names the format uses, in
// enum order.
const std::vector<std::string> kSignalSources = {"time", "input", "state", "effort", "flow"};
const std::vector<std::string> kSignalFunctions = {"linear", "sin", "cos"};
const std::vector<std::string> kElementKinds = {"Se", "Sf", "MSe", "MSf", "R", "C", "I", "TF", "GY", "MTF", "MGY",
                                                "0", "1", "FI"};

Signal parse_signal(const JsonValue& value) {
  JsonReader reader(value);
  Signal s;
  s.source = static_cast<Signal::Source>(reader.required("source").one_of(kSignalSources, "signal source"));
  if (s.source != Signal::Source::time) s.name = reader.required<std::string>("name");
  if (auto f = reader.find("function")) s.function = static_cast<Signal::Function>(f->one_of(kSignalFunctions, "signal function"));
  s.gain = reader.optional<double>("gain", s.gain);
  s.offset = reader.optional<double>("offset", s.offset);
  reader.finish();
  return s;
}

json signal_json(const Signal& s) {
  json j = {{"source", kSignalSources[static_cast<std::size_t>(s.source)]}};
  if (s.source != Signal::Source::time) j["name"] = s.name;
  j["function"] = kSignalFunctions[static_cast<std::size_t>(s.function)];
  j["gain"] = s.gain;
  j["offset"] = s.offset;
  return j;
}

ResistorLaw parse_law(const JsonValue& value) {
  JsonReader reader(value);
  const std::size_t kind =
      reader.required("kind").one_of({"linear", "atan", "tanh", "custom", "hunt_crossley"}, "resistor law");
  ResistorLaw law;
  if (kind == 0) {
    law = ResistorLaw::linear(reader.required<double>("resistance"));
  } else if (kind == 1 || kind == 2) {
    const double F = reader.required<double>("saturation");
    const double k = reader.required<double>("sharpness");
    law = kind == 1 ? ResistorLaw::atan(F, k) : ResistorLaw::tanh(F, k);
  } else if (kind == 3) {
    law = ResistorLaw::custom(reader.required<std::string>("name"));
  } else {
    law = ResistorLaw::hunt_crossley(reader.required<double>("damping"));
  }
  if (auto modulation = reader.find("modulation")) law.modulation = parse_signal(*modulation);
  reader.finish();
  return law;
}

json law_json(const ResistorLaw& l) {
  json j;
  switch (l.kind) {
    case ResistorLaw::Kind::linear: j = {{"kind", "linear"}, {"resistance", l.resistance}}; break;
    case ResistorLaw::Kind::atan: j = {{"kind", "atan"}, {"saturation", l.saturation}, {"sharpness", l.sharpness}}; break;
    case ResistorLaw::Kind::tanh: j = {{"kind", "tanh"}, {"saturation", l.saturation}, {"sharpness", l.sharpness}}; break;
    case ResistorLaw::Kind::custom: j = {{"kind", "custom"}, {"name", l.custom_name}}; break;
    case ResistorLaw::Kind::hunt_crossley: j = {{"kind", "hunt_crossley"}, {"damping", l.damping}}; break;
  }
  if (l.modulation) j["modulation"] = signal_json(*l.modulation);
  return j;
}

// A capacitor's law other than linear (whose capacitance is the element's value).
CapacitorLaw parse_capacitor_law(const JsonValue& value) {
  JsonReader reader(value);
  reader.required("kind").one_of({"one_sided_power"}, "capacitor law");
  const double stiffness = reader.required<double>("stiffness");
  const double exponent = reader.required<double>("exponent");
  reader.finish();
  return CapacitorLaw::one_sided_power(stiffness, exponent);
}

json capacitor_law_json(const CapacitorLaw& l) {
  return {{"kind", "one_sided_power"}, {"stiffness", l.stiffness}, {"exponent", l.exponent}};
}

// The kind-specific field of an element holding its constant value, if any.
const char* value_field(ElementKind kind) {
  switch (kind) {
    case ElementKind::Se: return "effort";
    case ElementKind::Sf: return "flow";
    case ElementKind::I: return "inertance";
    case ElementKind::C: return "capacitance";
    case ElementKind::TF: case ElementKind::GY: return "modulus";
    default: return nullptr;
  }
}

bool has_initial(ElementKind kind) {
  return kind == ElementKind::I || kind == ElementKind::C || kind == ElementKind::FI;
}

}  // namespace

BondGraph bond_graph_from_json(const json& j) {
  JsonReader top(j, "", "bond graph");
  top.known("comment");
  top.known("states");  // written by to_json(CompiledBondGraph); the states follow from the graph
  top.known("drive");
  top.known("operations");
  top.known("wheel_inertia");  // model.describe's, with the report of the path the compiler took
  top.known("report");
  if (auto format = top.find("format"); format && format->string() != "twomr-bond-graph") {
    format->fail("must be \"twomr-bond-graph\" (got \"" + format->string() + "\")");
  }
  if (auto version = top.find("version"); version && version->integer() != 1) {
    version->fail("must be 1, the only version understood (got " + std::to_string(version->integer()) + ")");
  }
  BondGraph g(top.optional<std::string>("name", ""));
  if (auto inputs = top.find("inputs")) {
    for (const JsonValue& input : inputs->elements("input names")) g.add_input(input.string());
  }
  for (const JsonValue& item : top.required("elements").elements("elements")) {
    // Elements are named by their name once they have one: "elements.coil.inertance".
    JsonReader first(item);
    Element e;
    e.name = first.required<std::string>("name");
    JsonReader reader(item.json(), "elements." + e.name);
    reader.known("name");
    reader.known("comment");
    const JsonValue kind = reader.required("kind");
    e.kind = *parse_element_kind(kElementKinds[kind.one_of(kElementKinds, "element kind")]);
    // A capacitor has a capacitance (linear) or a law.
    if (auto law = e.kind == ElementKind::C ? reader.find("law") : std::nullopt) {
      e.capacitor_law = parse_capacitor_law(*law);
    } else if (const char* field = value_field(e.kind)) {
      e.value = reader.required<double>(field);
    }
    if (has_initial(e.kind)) e.initial = reader.optional<double>("initial", e.initial);
    if (e.kind == ElementKind::MSe || e.kind == ElementKind::MSf) e.signal = parse_signal(reader.required("signal"));
    if (e.kind == ElementKind::MTF || e.kind == ElementKind::MGY) e.signal = parse_signal(reader.required("modulus"));
    if (e.kind == ElementKind::R) e.law = parse_law(reader.required("law"));
    reader.finish();
    g.add(std::move(e));
  }
  std::vector<std::pair<std::size_t, JsonValue>> declared_causality;
  const std::vector<JsonValue> bonds = top.required("bonds").elements("bonds");
  for (std::size_t n = 0; n < bonds.size(); ++n) {
    JsonReader first(bonds[n]);
    const std::string name = first.required<std::string>("name");
    JsonReader reader(bonds[n].json(), "bonds." + name);
    reader.known("name");
    reader.known("comment");
    const std::string from = reader.required<std::string>("from");
    const std::string to = reader.required<std::string>("to");
    if (auto causality = reader.find("causality")) declared_causality.emplace_back(n, *causality);
    reader.finish();
    g.bond(name, from, to);
  }
  top.finish();
  g.validate();
  if (!declared_causality.empty()) {
    // A graph with storage in derivative causality has the causality the compiler gives it (the
    // dependent storage sets its own effort or flow, eliminated or as an algebraic variable).
    std::vector<EffortSetter> causality;
    try {
      causality = assign_causality(g);
    } catch (const CausalityError& e) {
      if (e.kind() == CausalityError::Kind::conflict) throw;
      CompileOptions options;
      options.track_energy = false;
      causality = CompiledBondGraph::compile(g, options)->causality;
    }
    for (const auto& [n, declared] : declared_causality) {
      const Bond& b = g.bonds()[n];
      const std::string path = "bonds." + b.name + ".causality";
      JsonReader reader(declared.json(), path);
      reader.known("flow_by");  // the other end, written by to_json; effort_by decides
      const std::string effort_by = reader.required<std::string>("effort_by");
      reader.finish();
      const std::string& assigned = causality[n] == EffortSetter::from ? b.from : b.to;
      if (effort_by != assigned) {
        throw InputError(path, "bond '" + b.name + "': the file says its effort is set by '" + effort_by +
                                   "', but causality assignment gives '" + assigned + "'");
      }
    }
  }
  return g;
}

json to_json(const BondGraph& g, const std::vector<EffortSetter>* causality) {
  json j = {{"format", "twomr-bond-graph"}, {"version", 1}, {"name", g.name()}, {"inputs", g.inputs()}};
  json elements = json::array();
  for (const Element& e : g.elements()) {
    json je = {{"name", e.name}, {"kind", to_string(e.kind)}};
    if (e.kind == ElementKind::C && !e.capacitor_law.is_linear()) {
      je["law"] = capacitor_law_json(e.capacitor_law);
    } else if (const char* field = value_field(e.kind)) {
      je[field] = e.value;
    }
    if (has_initial(e.kind)) je["initial"] = e.initial;
    if (e.kind == ElementKind::MSe || e.kind == ElementKind::MSf) je["signal"] = signal_json(e.signal);
    if (e.kind == ElementKind::MTF || e.kind == ElementKind::MGY) je["modulus"] = signal_json(e.signal);
    if (e.kind == ElementKind::R) je["law"] = law_json(e.law);
    elements.push_back(std::move(je));
  }
  j["elements"] = std::move(elements);
  json bonds = json::array();
  for (std::size_t n = 0; n < g.bonds().size(); ++n) {
    const Bond& b = g.bonds()[n];
    json jb = {{"name", b.name}, {"from", b.from}, {"to", b.to}};
    if (causality) {
      const bool from_sets = (*causality)[n] == EffortSetter::from;
      jb["causality"] = {{"effort_by", from_sets ? b.from : b.to}, {"flow_by", from_sets ? b.to : b.from}};
    }
    bonds.push_back(std::move(jb));
  }
  j["bonds"] = std::move(bonds);
  return j;
}

json to_json(const CompiledBondGraph& compiled) {
  json j = to_json(compiled.graph(), &compiled.causality());
  json states = json::array();
  for (const std::string& name : compiled.state_names()) {
    auto index = compiled.graph().element_index(name);
    std::string kind = "energy";
    if (index) {
      switch (compiled.graph().elements()[*index].kind) {
        case ElementKind::I: kind = "momentum"; break;
        case ElementKind::C: kind = "displacement"; break;
        default: kind = "integral"; break;
      }
    }
    states.push_back({{"name", name}, {"element", index ? name : ""}, {"kind", kind}});
  }
  j["states"] = std::move(states);
  return j;
}

}  // namespace twomr::sim
