// Sequential causality assignment (Karnopp, Margolis & Rosenberg): sources, then storage in
// integral causality, each propagated through junctions and two-ports. What cannot be assigned
// that way is reported by name rather than guessed.
#include <deque>
#include <optional>
#include <set>

#include "bond_graph_internal.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

const char* const kConflictRemedy =
    "To make the graph solvable: remove one of them, or put a storage element or a resistor between them.";

class CausalityAssigner {
 public:
  explicit CausalityAssigner(const BondGraph& g)
      : g_(g), setter_(g.bonds().size()), origin_(g.bonds().size(), kNone) {}

  std::vector<EffortSetter> run() {
    const auto& elements = g_.elements();
    for (std::size_t k = 0; k < elements.size(); ++k) {
      switch (elements[k].kind) {
        case ElementKind::Se: case ElementKind::MSe: case ElementKind::FI:
          impose(k, /*element_sets_effort=*/true);
          break;
        case ElementKind::Sf: case ElementKind::MSf:
          impose(k, false);
          break;
        default: break;
      }
    }
    for (std::size_t k = 0; k < elements.size(); ++k) {
      const ElementKind kind = elements[k].kind;
      if (kind != ElementKind::I && kind != ElementKind::C) continue;
      const bool integral_sets_effort = kind == ElementKind::C;
      const std::size_t b = g_.bonds_of(k).front();
      if (auto sets = sets_effort(b, k)) {
        if (*sets != integral_sets_effort) report_derivative(k, b);
        continue;
      }
      assign(b, k, integral_sets_effort, k);
      propagate();
    }
    report_unassigned();
    check_resistor_laws();
    std::vector<EffortSetter> result;
    result.reserve(setter_.size());
    for (const auto& s : setter_) result.push_back(*s);
    return result;
  }

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);

  const std::string& name(std::size_t k) const { return g_.elements()[k].name; }
  std::size_t other_end(std::size_t b, std::size_t k) const {
    const Bond& bond = g_.bonds()[b];
    const std::size_t from = *g_.element_index(bond.from);
    return from == k ? *g_.element_index(bond.to) : from;
  }
  bool is_from(std::size_t b, std::size_t k) const { return g_.bonds()[b].from == name(k); }

  // Whether element k computes the effort of bond b, if b has causality yet.
  std::optional<bool> sets_effort(std::size_t b, std::size_t k) const {
    if (!setter_[b]) return std::nullopt;
    return (*setter_[b] == EffortSetter::from) == is_from(b, k);
  }

  void assign(std::size_t b, std::size_t k, bool k_sets_effort, std::size_t origin) {
    const bool from_sets = k_sets_effort == is_from(b, k);
    setter_[b] = from_sets ? EffortSetter::from : EffortSetter::to;
    origin_[b] = origin;
    const Bond& bond = g_.bonds()[b];
    queue_.push_back(*g_.element_index(bond.from));
    queue_.push_back(*g_.element_index(bond.to));
  }

  void impose(std::size_t k, bool element_sets_effort) {
    const std::size_t b = g_.bonds_of(k).front();
    if (auto sets = sets_effort(b, k)) {
      if (*sets != element_sets_effort) {
        const std::size_t j = other_end(b, k);
        throw CausalityError(CausalityError::Kind::conflict, {name(k), name(origin_[b])}, name(j),
                             "causal conflict at '" + name(j) + "': source '" + name(k) +
                                 "' and '" + name(origin_[b]) + "' both fix the same variable. " + kConflictRemedy);
      }
      return;
    }
    assign(b, k, element_sets_effort, k);
    propagate();
  }

  void propagate() {
    while (!queue_.empty()) {
      const std::size_t k = queue_.front();
      queue_.pop_front();
      constrain(k);
    }
  }

  // Applies the causal constraint of element k to its bonds.
  void constrain(std::size_t k) {
    const Element& e = g_.elements()[k];
    const auto& bonds = g_.bonds_of(k);
    switch (e.kind) {
      case ElementKind::Zero:
      case ElementKind::One: {
        // A 0-junction receives its effort from exactly one bond; a 1-junction its flow. Counted
        // as "bonds on which the junction does not compute the shared variable".
        const bool zero = e.kind == ElementKind::Zero;
        std::vector<std::size_t> deciders, open;
        for (std::size_t b : bonds) {
          auto sets = sets_effort(b, k);
          if (!sets) {
            open.push_back(b);
          } else if (zero ? !*sets : *sets) {
            deciders.push_back(b);
          }
        }
        const char* what = zero ? "effort" : "flow";
        if (deciders.size() > 1) {
          throw CausalityError(CausalityError::Kind::conflict,
                               {name(origin_[deciders[0]]), name(origin_[deciders[1]])}, e.name,
                               std::string("causal conflict at junction '") + e.name + "': its " + what +
                                   " is fixed both by '" + name(origin_[deciders[0]]) + "' and by '" +
                                   name(origin_[deciders[1]]) + "'. " + kConflictRemedy);
        }
        if (deciders.size() == 1) {
          for (std::size_t b : open) assign(b, k, zero, origin_[deciders[0]]);
        } else if (open.size() == 1) {
          const std::size_t origin = first_origin(bonds, open[0]);
          assign(open[0], k, !zero, origin);
        } else if (open.empty()) {
          std::vector<std::string> involved;
          for (std::size_t b : bonds) involved.push_back(name(origin_[b]));
          throw CausalityError(CausalityError::Kind::conflict, unique(involved), e.name,
                               std::string("causal conflict at junction '") + e.name + "': every bond imposes its " +
                                   (zero ? "flow" : "effort") + ", so nothing fixes its " + what +
                                   ". To make the graph solvable: change one of those sources into the other kind, "
                                   "or add a storage element or a resistor on the junction.");
        }
        break;
      }
      case ElementKind::TF:
      case ElementKind::MTF:
      case ElementKind::GY:
      case ElementKind::MGY: {
        // TF: effort enters on one side and leaves on the other; GY: both sides alike.
        const bool same = e.kind == ElementKind::GY || e.kind == ElementKind::MGY;
        auto s0 = sets_effort(bonds[0], k);
        auto s1 = sets_effort(bonds[1], k);
        if (s0 && s1) {
          if ((*s0 == *s1) != same) {
            throw CausalityError(CausalityError::Kind::conflict,
                                 {name(origin_[bonds[0]]), name(origin_[bonds[1]])}, e.name,
                                 "causal conflict at " + to_string(e.kind) + " '" + e.name + "' between '" +
                                     name(origin_[bonds[0]]) + "' and '" + name(origin_[bonds[1]]) + "'. " +
                                     kConflictRemedy);
          }
        } else if (s0) {
          assign(bonds[1], k, same ? *s0 : !*s0, origin_[bonds[0]]);
        } else if (s1) {
          assign(bonds[0], k, same ? *s1 : !*s1, origin_[bonds[1]]);
        }
        break;
      }
      default:
        break;
    }
  }

  std::size_t first_origin(const std::vector<std::size_t>& bonds, std::size_t except) const {
    for (std::size_t b : bonds) {
      if (b != except && origin_[b] != kNone) return origin_[b];
    }
    return kNone;
  }

  static std::vector<std::string> unique(const std::vector<std::string>& names) {
    std::vector<std::string> out;
    for (const auto& n : names) {
      bool seen = false;
      for (const auto& o : out) seen = seen || o == n;
      if (!seen) out.push_back(n);
    }
    return out;
  }

  [[noreturn]] void report_derivative(std::size_t k, std::size_t b) const {
    const std::size_t j = other_end(b, k);
    const std::string& cause = name(origin_[b]);
    const Element& c = g_.elements()[origin_[b]];
    const bool inertia = g_.elements()[k].kind == ElementKind::I;
    const bool by_source = c.kind == ElementKind::Se || c.kind == ElementKind::Sf || c.kind == ElementKind::MSe ||
                           c.kind == ElementKind::MSf;
    const std::string remedy =
        by_source ? std::string(" To make the graph solvable: change ") + to_string(c.kind) + " '" + cause +
                        "' into " + (inertia ? "an effort" : "a flow") + " source, or add " +
                        (inertia ? "a compliance (C)" : "an inertia (I)") + " between it and '" + name(k) + "'."
                  : std::string(" To make the graph solvable: add ") +
                        (inertia ? "a compliance (C) between the two inertias (an elastic coupling)"
                                 : "an inertia (I) or a resistor between the two capacitors") +
                        ", or merge the two " + (inertia ? "inertias" : "capacitances") + " into one.";
    throw CausalityError(CausalityError::Kind::derivative, {name(k), cause}, name(j),
                         to_string(g_.elements()[k].kind) + " '" + name(k) + "' is in derivative causality: its " +
                             (inertia ? "flow" : "effort") + " is already fixed at '" + name(j) + "' by " +
                             to_string(c.kind) + " '" + cause + "', so it is not an independent state." + remedy);
  }

  void report_unassigned() const {
    std::vector<std::string> resistors, junctions;
    for (std::size_t b = 0; b < setter_.size(); ++b) {
      if (setter_[b]) continue;
      const Bond& bond = g_.bonds()[b];
      for (const std::string* end : {&bond.from, &bond.to}) {
        const Element& e = g_.element(*end);
        if (e.kind == ElementKind::R) resistors.push_back(e.name);
        if (e.kind == ElementKind::Zero || e.kind == ElementKind::One) junctions.push_back(e.name);
      }
    }
    if (resistors.empty() && junctions.empty()) return;
    resistors = unique(resistors);
    junctions = unique(junctions);
    std::string list;
    for (const auto& r : resistors) list += (list.empty() ? "'" : ", '") + r + "'";
    const std::string junction = junctions.empty() ? "" : junctions.front();
    throw CausalityError(CausalityError::Kind::algebraic_loop, resistors.empty() ? junctions : resistors, junction,
                         "algebraic loop: the causality of resistor(s) " + (list.empty() ? "(none)" : list) +
                             " is fixed by no source or storage element; the loop closes at junction '" +
                             junction + "' (add a storage element to the loop, or solve it as a DAE)");
  }

  void check_resistor_laws() const {
    for (std::size_t k = 0; k < g_.elements().size(); ++k) {
      const Element& e = g_.elements()[k];
      if (e.kind != ElementKind::R || e.law.invertible()) continue;
      const std::size_t b = g_.bonds_of(k).front();
      if (!*sets_effort(b, k)) {
        const std::size_t j = other_end(b, k);
        throw CausalityError(CausalityError::Kind::conflict, {e.name, name(origin_[b])}, name(j),
                             "resistor '" + e.name + "' has a nonlinear or modulated law, which needs flow-in causality, "
                             "but '" + name(origin_[b]) + "' fixes its effort at '" + name(j) + "'. To make "
                             "the graph solvable: give it its flow (an inertia in series with it), or use a linear "
                             "law, which takes either causality.");
      }
    }
  }

  const BondGraph& g_;
  std::vector<std::optional<EffortSetter>> setter_;
  std::vector<std::size_t> origin_;
  std::deque<std::size_t> queue_;
};

}  // namespace

std::vector<EffortSetter> assign_causality(const BondGraph& g) {
  g.validate();
  return CausalityAssigner(g).run();
}

}  // namespace twomr::sim
