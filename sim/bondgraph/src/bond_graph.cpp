// Bond-graph structure: building, validation.
#include "twomr/bondgraph/bond_graph.hpp"

#include <cmath>
#include <mutex>
#include <utility>

#include "bond_graph_internal.hpp"

namespace twomr::sim {

std::string to_string(ElementKind kind) {
  switch (kind) {
    case ElementKind::Se: return "Se";
    case ElementKind::Sf: return "Sf";
    case ElementKind::MSe: return "MSe";
    case ElementKind::MSf: return "MSf";
    case ElementKind::R: return "R";
    case ElementKind::C: return "C";
    case ElementKind::I: return "I";
    case ElementKind::TF: return "TF";
    case ElementKind::GY: return "GY";
    case ElementKind::MTF: return "MTF";
    case ElementKind::MGY: return "MGY";
    case ElementKind::Zero: return "0";
    case ElementKind::One: return "1";
    case ElementKind::FI: return "FI";
  }
  return "?";
}

std::optional<ElementKind> parse_element_kind(const std::string& text) {
  static const std::map<std::string, ElementKind> kinds = {
      {"Se", ElementKind::Se}, {"Sf", ElementKind::Sf},   {"MSe", ElementKind::MSe},
      {"MSf", ElementKind::MSf}, {"R", ElementKind::R},   {"C", ElementKind::C},
      {"I", ElementKind::I},   {"TF", ElementKind::TF},   {"GY", ElementKind::GY},
      {"MTF", ElementKind::MTF}, {"MGY", ElementKind::MGY}, {"0", ElementKind::Zero},
      {"1", ElementKind::One}, {"FI", ElementKind::FI}};
  auto it = kinds.find(text);
  if (it == kinds.end()) return std::nullopt;
  return it->second;
}

Signal Signal::time(double gain) {
  Signal s;
  s.source = Source::time;
  s.gain = gain;
  return s;
}
Signal Signal::input(std::string name, double gain) {
  Signal s;
  s.source = Source::input;
  s.name = std::move(name);
  s.gain = gain;
  return s;
}
Signal Signal::state(std::string element, Function function, double gain) {
  Signal s;
  s.source = Source::state;
  s.name = std::move(element);
  s.function = function;
  s.gain = gain;
  return s;
}
Signal Signal::effort(std::string bond, double gain) {
  Signal s;
  s.source = Source::effort;
  s.name = std::move(bond);
  s.gain = gain;
  return s;
}
Signal Signal::flow(std::string bond, double gain) {
  Signal s;
  s.source = Source::flow;
  s.name = std::move(bond);
  s.gain = gain;
  return s;
}

ResistorLaw ResistorLaw::linear(double resistance) {
  ResistorLaw l;
  l.kind = Kind::linear;
  l.resistance = resistance;
  return l;
}
ResistorLaw ResistorLaw::atan(double saturation, double sharpness) {
  ResistorLaw l;
  l.kind = Kind::atan;
  l.saturation = saturation;
  l.sharpness = sharpness;
  return l;
}
ResistorLaw ResistorLaw::tanh(double saturation, double sharpness) {
  ResistorLaw l;
  l.kind = Kind::tanh;
  l.saturation = saturation;
  l.sharpness = sharpness;
  return l;
}
ResistorLaw ResistorLaw::custom(std::string name) {
  ResistorLaw l;
  l.kind = Kind::custom;
  l.custom_name = std::move(name);
  return l;
}

ResistorLaw ResistorLaw::hunt_crossley(double damping) {
  ResistorLaw l;
  l.kind = Kind::hunt_crossley;
  l.damping = damping;
  return l;
}

ResistorLaw ResistorLaw::modulated_by(Signal signal) const {
  ResistorLaw l = *this;
  l.modulation = std::move(signal);
  return l;
}

CapacitorLaw CapacitorLaw::linear() { return {}; }

CapacitorLaw CapacitorLaw::one_sided_power(double stiffness, double exponent) {
  CapacitorLaw l;
  l.kind = Kind::one_sided_power;
  l.stiffness = stiffness;
  l.exponent = exponent;
  return l;
}

namespace {
struct LawRegistry {
  std::mutex mutex;
  std::map<std::string, std::shared_ptr<const detail::CustomLaw>> laws;
};
LawRegistry& law_registry() {
  static LawRegistry registry;
  return registry;
}
}  // namespace

void register_resistor_law(const std::string& name, std::function<double(double)> phi,
                           std::function<double(double)> dphi_df) {
  if (name.empty()) throw InputError("law.name", "a custom resistor law needs a name");
  if (!phi || !dphi_df) throw InputError("law." + name, "a custom resistor law needs phi and dphi/df");
  auto& reg = law_registry();
  std::lock_guard lock(reg.mutex);
  if (reg.laws.count(name)) {
    throw InputError("law." + name, "resistor law '" + name + "' is already registered");
  }
  reg.laws[name] = std::make_shared<detail::CustomLaw>(detail::CustomLaw{std::move(phi), std::move(dphi_df)});
}

namespace detail {
std::shared_ptr<const CustomLaw> find_resistor_law(const std::string& name) {
  auto& reg = law_registry();
  std::lock_guard lock(reg.mutex);
  auto it = reg.laws.find(name);
  return it == reg.laws.end() ? nullptr : it->second;
}

int port_count(ElementKind kind) {
  switch (kind) {
    case ElementKind::Se: case ElementKind::Sf: case ElementKind::MSe: case ElementKind::MSf:
    case ElementKind::R: case ElementKind::C: case ElementKind::I: case ElementKind::FI:
      return 1;
    case ElementKind::TF: case ElementKind::GY: case ElementKind::MTF: case ElementKind::MGY:
      return 2;
    case ElementKind::Zero: case ElementKind::One:
      return -1;
  }
  return 0;
}

std::string element_field(const Element& e, const std::string& field) {
  return "elements." + e.name + (field.empty() ? "" : "." + field);
}
}  // namespace detail

BondGraph::BondGraph(std::string name) : name_(std::move(name)) {}

void BondGraph::add_name(const std::string& name, const char* what) {
  if (name.empty()) throw InputError(what, std::string("every ") + what + " needs a non-empty name");
}

BondGraph& BondGraph::add_input(const std::string& name) {
  add_name(name, "input");
  for (const auto& existing : inputs_) {
    if (existing == name) throw InputError("inputs." + name, "duplicate input '" + name + "'");
  }
  inputs_.push_back(name);
  return *this;
}

BondGraph& BondGraph::add(Element element) {
  add_name(element.name, "element");
  if (element_by_name_.count(element.name)) {
    throw InputError("elements." + element.name, "duplicate element name '" + element.name + "'");
  }
  element_by_name_[element.name] = elements_.size();
  elements_.push_back(std::move(element));
  attached_.emplace_back();
  return *this;
}

namespace {
Element make(const std::string& name, ElementKind kind, double value = 0, double initial = 0) {
  Element e;
  e.name = name;
  e.kind = kind;
  e.value = value;
  e.initial = initial;
  return e;
}
Element with_signal(const std::string& name, ElementKind kind, Signal signal) {
  Element e = make(name, kind);
  e.signal = std::move(signal);
  return e;
}
}  // namespace

BondGraph& BondGraph::se(const std::string& name, double effort) { return add(make(name, ElementKind::Se, effort)); }
BondGraph& BondGraph::sf(const std::string& name, double flow) { return add(make(name, ElementKind::Sf, flow)); }
BondGraph& BondGraph::mse(const std::string& name, Signal signal) {
  return add(with_signal(name, ElementKind::MSe, std::move(signal)));
}
BondGraph& BondGraph::msf(const std::string& name, Signal signal) {
  return add(with_signal(name, ElementKind::MSf, std::move(signal)));
}
BondGraph& BondGraph::r(const std::string& name, double resistance) {
  return r(name, ResistorLaw::linear(resistance));
}
BondGraph& BondGraph::r(const std::string& name, ResistorLaw law) {
  Element e = make(name, ElementKind::R);
  e.law = std::move(law);
  return add(std::move(e));
}
BondGraph& BondGraph::c(const std::string& name, double capacitance, double initial_displacement) {
  return add(make(name, ElementKind::C, capacitance, initial_displacement));
}
BondGraph& BondGraph::c(const std::string& name, CapacitorLaw law, double initial_displacement) {
  Element e = make(name, ElementKind::C, 0, initial_displacement);
  e.capacitor_law = law;
  return add(std::move(e));
}
BondGraph& BondGraph::i(const std::string& name, double inertance, double initial_momentum) {
  return add(make(name, ElementKind::I, inertance, initial_momentum));
}
BondGraph& BondGraph::tf(const std::string& name, double modulus) { return add(make(name, ElementKind::TF, modulus)); }
BondGraph& BondGraph::gy(const std::string& name, double modulus) { return add(make(name, ElementKind::GY, modulus)); }
BondGraph& BondGraph::mtf(const std::string& name, Signal modulus) {
  return add(with_signal(name, ElementKind::MTF, std::move(modulus)));
}
BondGraph& BondGraph::mgy(const std::string& name, Signal modulus) {
  return add(with_signal(name, ElementKind::MGY, std::move(modulus)));
}
BondGraph& BondGraph::zero(const std::string& name) { return add(make(name, ElementKind::Zero)); }
BondGraph& BondGraph::one(const std::string& name) { return add(make(name, ElementKind::One)); }
BondGraph& BondGraph::fi(const std::string& name, double initial) { return add(make(name, ElementKind::FI, 0, initial)); }

BondGraph& BondGraph::bond(const std::string& name, const std::string& from, const std::string& to) {
  add_name(name, "bond");
  if (bond_by_name_.count(name)) throw InputError("bonds." + name, "duplicate bond name '" + name + "'");
  if (element_by_name_.count(name)) {
    throw InputError("bonds." + name, "bond name '" + name + "' is already an element's name");
  }
  auto f = element_by_name_.find(from);
  if (f == element_by_name_.end()) {
    throw InputError("bonds." + name + ".from", "bond '" + name + "' starts at unknown element '" + from + "'");
  }
  auto t = element_by_name_.find(to);
  if (t == element_by_name_.end()) {
    throw InputError("bonds." + name + ".to", "bond '" + name + "' ends at unknown element '" + to + "'");
  }
  if (f->second == t->second) {
    throw InputError("bonds." + name, "bond '" + name + "' joins element '" + from + "' to itself");
  }
  bond_by_name_[name] = bonds_.size();
  attached_[f->second].push_back(bonds_.size());
  attached_[t->second].push_back(bonds_.size());
  bonds_.push_back(Bond{name, from, to});
  return *this;
}

std::optional<std::size_t> BondGraph::element_index(const std::string& name) const {
  auto it = element_by_name_.find(name);
  if (it == element_by_name_.end()) return std::nullopt;
  return it->second;
}

std::optional<std::size_t> BondGraph::bond_index(const std::string& name) const {
  auto it = bond_by_name_.find(name);
  if (it == bond_by_name_.end()) return std::nullopt;
  return it->second;
}

const Element& BondGraph::element(const std::string& name) const {
  auto index = element_index(name);
  if (!index) throw InputError("elements." + name, "unknown element '" + name + "'");
  return elements_[*index];
}

namespace {
void require_finite(const Element& e, const std::string& field, double v) {
  if (!std::isfinite(v)) {
    throw InputError(detail::element_field(e, field),
                     to_string(e.kind) + " '" + e.name + "': " + field + " must be finite");
  }
}
void require_positive(const Element& e, const std::string& field, double v) {
  require_finite(e, field, v);
  if (!(v > 0)) {
    throw InputError(detail::element_field(e, field),
                     to_string(e.kind) + " '" + e.name + "': " + field + " must be > 0 (got " +
                         std::to_string(v) + ")");
  }
}
}  // namespace

void BondGraph::check_signal(const Element& e, const std::string& label, const std::string& field,
                             const Signal& s) const {
  require_finite(e, field + ".gain", s.gain);
  require_finite(e, field + ".offset", s.offset);
  const std::string where = detail::element_field(e, field + ".name");
  switch (s.source) {
    case Signal::Source::time: break;
    case Signal::Source::input: {
      bool found = false;
      for (const auto& in : inputs_) found = found || in == s.name;
      if (!found) throw InputError(where, label + ": signal names unknown input '" + s.name + "'");
      break;
    }
    case Signal::Source::state: {
      auto idx = element_index(s.name);
      if (!idx) throw InputError(where, label + ": signal names unknown element '" + s.name + "'");
      const ElementKind k2 = elements_[*idx].kind;
      if (k2 != ElementKind::I && k2 != ElementKind::C && k2 != ElementKind::FI) {
        throw InputError(where, label + ": signal source '" + s.name + "' is a " + to_string(k2) +
                                    ", which has no state (use an I, C or FI)");
      }
      break;
    }
    case Signal::Source::effort:
    case Signal::Source::flow:
      if (!bond_index(s.name)) {
        throw InputError(where, label + ": signal names unknown bond '" + s.name + "'");
      }
      break;
  }
}

void BondGraph::validate() const {
  for (std::size_t k = 0; k < elements_.size(); ++k) {
    const Element& e = elements_[k];
    const auto& attached = attached_[k];
    const int ports = detail::port_count(e.kind);
    const std::string label = to_string(e.kind) + " '" + e.name + "'";
    if (ports == 1 && attached.size() != 1) {
      throw InputError(detail::element_field(e, "bonds"),
                       label + " has " + std::to_string(attached.size()) + " bonds; it takes exactly one");
    }
    if (ports == 2) {
      if (attached.size() != 2) {
        throw InputError(detail::element_field(e, "bonds"),
                         label + " has " + std::to_string(attached.size()) +
                             " bonds; it takes one bond in and one bond out");
      }
      const bool first_in = bonds_[attached[0]].to == e.name;
      const bool second_in = bonds_[attached[1]].to == e.name;
      if (first_in == second_in) {
        throw InputError(detail::element_field(e, "bonds"),
                         label + " needs one bond pointing in and one pointing out");
      }
    }
    if (ports == -1 && attached.empty()) {
      throw InputError(detail::element_field(e, "bonds"), label + " has no bonds");
    }
    switch (e.kind) {
      case ElementKind::Se: require_finite(e, "effort", e.value); break;
      case ElementKind::Sf: require_finite(e, "flow", e.value); break;
      case ElementKind::I:
        require_positive(e, "inertance", e.value);
        require_finite(e, "initial", e.initial);
        break;
      case ElementKind::C:
        if (e.capacitor_law.is_linear()) {
          require_positive(e, "capacitance", e.value);
        } else {
          require_positive(e, "law.stiffness", e.capacitor_law.stiffness);
          require_finite(e, "law.exponent", e.capacitor_law.exponent);
          if (!(e.capacitor_law.exponent >= 1)) {
            throw InputError(detail::element_field(e, "law.exponent"),
                             label + ": exponent must be >= 1 (got " + std::to_string(e.capacitor_law.exponent) + ")");
          }
        }
        require_finite(e, "initial", e.initial);
        break;
      case ElementKind::FI: require_finite(e, "initial", e.initial); break;
      case ElementKind::TF:
      case ElementKind::GY:
        require_finite(e, "modulus", e.value);
        if (e.value == 0) {
          throw InputError(detail::element_field(e, "modulus"), label + ": modulus must not be zero");
        }
        break;
      case ElementKind::R:
        switch (e.law.kind) {
          case ResistorLaw::Kind::linear:
            require_finite(e, "law.resistance", e.law.resistance);
            if (e.law.resistance < 0) {
              throw InputError(detail::element_field(e, "law.resistance"),
                               label + ": resistance must be >= 0 (a negative one creates energy)");
            }
            break;
          case ResistorLaw::Kind::atan:
          case ResistorLaw::Kind::tanh:
            require_positive(e, "law.saturation", e.law.saturation);
            require_positive(e, "law.sharpness", e.law.sharpness);
            break;
          case ResistorLaw::Kind::custom:
            if (!detail::find_resistor_law(e.law.custom_name)) {
              throw InputError(detail::element_field(e, "law.name"),
                               label + ": no resistor law named '" + e.law.custom_name + "' is registered");
            }
            break;
          case ResistorLaw::Kind::hunt_crossley:
            require_finite(e, "law.damping", e.law.damping);
            if (e.law.damping < 0) {
              throw InputError(detail::element_field(e, "law.damping"),
                               label + ": damping must be >= 0 (a negative one creates energy)");
            }
            break;
        }
        if (e.law.modulation) check_signal(e, label, "law.modulation", *e.law.modulation);
        break;
      case ElementKind::MSe:
      case ElementKind::MSf:
      case ElementKind::MTF:
      case ElementKind::MGY: {
                const std::string field = (e.kind == ElementKind::MSe || e.kind == ElementKind::MSf) ? "signal" : "modulus";
        check_signal(e, label, field, e.signal);
        break;
      }
      case ElementKind::Zero:
      case ElementKind::One:
        break;
    }
  }
}

CausalityError::CausalityError(Kind kind, std::vector<std::string> elements, std::string junction,
                               const std::string& message)
    : InputError(elements.empty() ? "causality" : "elements." + elements.front(), message),
      kind_(kind),
      elements_(std::move(elements)),
      junction_(std::move(junction)) {}

}  // namespace twomr::sim
