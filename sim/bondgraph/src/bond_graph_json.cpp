// The bond-graph exchange format (docs/bondgraph-format.md).
#include <cmath>
#include <set>

#include "bond_graph_internal.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

using nlohmann::json;

// path "" is the top level of the file, whose fields are named bare ("bonds", not ".bonds").
const json& require(const json& j, const std::string& key, const std::string& path) {
  const std::string field = path.empty() ? key : path + "." + key;
  if (!j.is_object()) throw InputError(path.empty() ? "graph" : path, (path.empty() ? "graph" : path) + " must be an object");
  auto it = j.find(key);
  if (it == j.end()) throw InputError(field, "missing field " + field);
  return *it;
}

double number(const json& j, const std::string& path) {
  if (!j.is_number()) throw InputError(path, path + " must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw InputError(path, path + " must be finite");
  return v;
}

std::string text(const json& j, const std::string& path) {
  if (!j.is_string()) throw InputError(path, path + " must be a string");
  return j.get<std::string>();
}

void only_keys(const json& j, const std::set<std::string>& allowed, const std::string& path) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!allowed.count(it.key())) throw InputError(path + "." + it.key(), "unknown field " + path + "." + it.key());
  }
}

Signal parse_signal(const json& j, const std::string& path) {
  if (!j.is_object()) throw InputError(path, path + " must be a signal object");
  only_keys(j, {"source", "name", "function", "gain", "offset"}, path);
  Signal s;
  const std::string source = text(require(j, "source", path), path + ".source");
  if (source == "time") s.source = Signal::Source::time;
  else if (source == "input") s.source = Signal::Source::input;
  else if (source == "state") s.source = Signal::Source::state;
  else if (source == "effort") s.source = Signal::Source::effort;
  else if (source == "flow") s.source = Signal::Source::flow;
  else throw InputError(path + ".source", "unknown signal source '" + source + "' (time, input, state, effort, flow)");
  if (s.source != Signal::Source::time) s.name = text(require(j, "name", path), path + ".name");
  if (j.contains("function")) {
    const std::string f = text(j.at("function"), path + ".function");
    if (f == "linear") s.function = Signal::Function::linear;
    else if (f == "sin") s.function = Signal::Function::sin;
    else if (f == "cos") s.function = Signal::Function::cos;
    else throw InputError(path + ".function", "unknown signal function '" + f + "' (linear, sin, cos)");
  }
  if (j.contains("gain")) s.gain = number(j.at("gain"), path + ".gain");
  if (j.contains("offset")) s.offset = number(j.at("offset"), path + ".offset");
  return s;
}

json signal_json(const Signal& s) {
  static const char* sources[] = {"time", "input", "state", "effort", "flow"};
  static const char* functions[] = {"linear", "sin", "cos"};
  json j = {{"source", sources[static_cast<int>(s.source)]}};
  if (s.source != Signal::Source::time) j["name"] = s.name;
  j["function"] = functions[static_cast<int>(s.function)];
  j["gain"] = s.gain;
  j["offset"] = s.offset;
  return j;
}

ResistorLaw parse_law(const json& j, const std::string& path) {
  if (!j.is_object()) throw InputError(path, path + " must be a law object");
  const std::string kind = text(require(j, "kind", path), path + ".kind");
  if (kind == "linear") {
    only_keys(j, {"kind", "resistance"}, path);
    return ResistorLaw::linear(number(require(j, "resistance", path), path + ".resistance"));
  }
  if (kind == "atan" || kind == "tanh") {
    only_keys(j, {"kind", "saturation", "sharpness"}, path);
    const double F = number(require(j, "saturation", path), path + ".saturation");
    const double k = number(require(j, "sharpness", path), path + ".sharpness");
    return kind == "atan" ? ResistorLaw::atan(F, k) : ResistorLaw::tanh(F, k);
  }
  if (kind == "custom") {
    only_keys(j, {"kind", "name"}, path);
    return ResistorLaw::custom(text(require(j, "name", path), path + ".name"));
  }
  throw InputError(path + ".kind", "unknown resistor law '" + kind + "' (linear, atan, tanh, custom)");
}

json law_json(const ResistorLaw& l) {
  switch (l.kind) {
    case ResistorLaw::Kind::linear: return {{"kind", "linear"}, {"resistance", l.resistance}};
    case ResistorLaw::Kind::atan: return {{"kind", "atan"}, {"saturation", l.saturation}, {"sharpness", l.sharpness}};
    case ResistorLaw::Kind::tanh: return {{"kind", "tanh"}, {"saturation", l.saturation}, {"sharpness", l.sharpness}};
    case ResistorLaw::Kind::custom: return {{"kind", "custom"}, {"name", l.custom_name}};
  }
  return {};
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
  if (!j.is_object()) throw InputError("", "a bond graph must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    static const std::set<std::string> top = {"format", "version", "name", "inputs", "elements", "bonds", "states",
                                              "comment", "drive", "operations"};
    if (!top.count(it.key())) throw InputError(it.key(), "unknown field " + it.key());
  }
  if (j.contains("format") && j.at("format") != "twomr-bond-graph") {
    throw InputError("format", "format must be \"twomr-bond-graph\"");
  }
  if (j.contains("version") && j.at("version") != 1) throw InputError("version", "only version 1 is understood");
  BondGraph g(j.contains("name") ? text(j.at("name"), "name") : "");
  if (j.contains("inputs")) {
    const json& inputs = j.at("inputs");
    if (!inputs.is_array()) throw InputError("inputs", "inputs must be an array of names");
    for (std::size_t n = 0; n < inputs.size(); ++n) g.add_input(text(inputs[n], "inputs[" + std::to_string(n) + "]"));
  }
  const json& elements = require(j, "elements", "");
  if (!elements.is_array()) throw InputError("elements", "elements must be an array");
  for (std::size_t n = 0; n < elements.size(); ++n) {
    const std::string path = "elements[" + std::to_string(n) + "]";
    const json& je = elements[n];
    Element e;
    e.name = text(require(je, "name", path), path + ".name");
    const std::string kind_text = text(require(je, "kind", "elements." + e.name), "elements." + e.name + ".kind");
    const auto kind = parse_element_kind(kind_text);
    if (!kind) {
      throw InputError("elements." + e.name + ".kind", "element '" + e.name + "' has unknown kind '" + kind_text +
                                           "' (Se, Sf, MSe, MSf, R, C, I, TF, GY, MTF, MGY, 0, 1, FI)");
    }
    e.kind = *kind;
    const std::string epath = "elements." + e.name;
    std::set<std::string> allowed = {"name", "kind", "comment"};
    if (const char* field = value_field(e.kind)) {
      allowed.insert(field);
      e.value = number(require(je, field, epath), epath + "." + field);
    }
    if (has_initial(e.kind)) {
      allowed.insert("initial");
      if (je.contains("initial")) e.initial = number(je.at("initial"), epath + ".initial");
    }
    if (e.kind == ElementKind::MSe || e.kind == ElementKind::MSf) {
      allowed.insert("signal");
      e.signal = parse_signal(require(je, "signal", epath), epath + ".signal");
    }
    if (e.kind == ElementKind::MTF || e.kind == ElementKind::MGY) {
      allowed.insert("modulus");
      e.signal = parse_signal(require(je, "modulus", epath), epath + ".modulus");
    }
    if (e.kind == ElementKind::R) {
      allowed.insert("law");
      e.law = parse_law(require(je, "law", epath), epath + ".law");
    }
    only_keys(je, allowed, epath);
    g.add(std::move(e));
  }
  const json& bonds = require(j, "bonds", "");
  if (!bonds.is_array()) throw InputError("bonds", "bonds must be an array");
  std::vector<std::pair<std::size_t, json>> declared_causality;
  for (std::size_t n = 0; n < bonds.size(); ++n) {
    const std::string path = "bonds[" + std::to_string(n) + "]";
    const json& jb = bonds[n];
    const std::string name = text(require(jb, "name", path), path + ".name");
    const std::string bpath = "bonds." + name;
    only_keys(jb, {"name", "from", "to", "causality", "comment"}, bpath);
    g.bond(name, text(require(jb, "from", bpath), bpath + ".from"), text(require(jb, "to", bpath), bpath + ".to"));
    if (jb.contains("causality")) declared_causality.emplace_back(n, jb.at("causality"));
  }
  g.validate();
  if (!declared_causality.empty()) {
    const auto causality = assign_causality(g);
    for (const auto& [n, jc] : declared_causality) {
      const Bond& b = g.bonds()[n];
      const std::string path = "bonds." + b.name + ".causality";
      const std::string effort_by = text(require(jc, "effort_by", path), path + ".effort_by");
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
    if (const char* field = value_field(e.kind)) je[field] = e.value;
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
