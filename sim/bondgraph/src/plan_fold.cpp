// Folding: the scalings that only junction sums read, folded into those sums (what rhs() and
// jacobian() run).
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {

// A scaling y = c*x whose result only junction sums read is folded into them: each term (y, k)
// becomes (x, k*c). Junction coefficients are +-1, so k*c*x rounds exactly as k*(c*x): the folded
// plan gives bit-identical derivatives with fewer operations. Slots that derivatives, power terms
// or signals read keep their operation.
void CompiledBondGraph::Plan::fold_scalings() {
  using namespace twomr::sim::plan;
  std::vector<bool> needed(slot_count, false);
  std::vector<bool> read_by_other(slot_count, false);
  for (const Derivative& d : derivatives) needed[d.slot] = true;
  for (const auto* list : {&supplied, &dissipated}) {
    for (const PowerTerm& p : *list) needed[p.effort_slot] = needed[p.flow_slot] = true;
  }
  for (const Operation& op : ops) {
    switch (op.code) {
      case Code::sum:
        for (std::uint32_t k = op.begin; k < op.end; ++k) {
          if (std::abs(terms[k].coefficient) != 1.0) read_by_other[terms[k].slot] = true;
        }
        break;
      case Code::scale: case Code::law: read_by_other[op.a] = true; break;
      case Code::mul: case Code::div: read_by_other[op.a] = read_by_other[op.m] = true; break;
      case Code::signal: if (op.source == Source::slot) read_by_other[op.a] = true; break;
      case Code::constant: case Code::state: break;
    }
  }
  struct Fold {
    std::uint32_t slot;
    double coefficient;
  };
  std::vector<std::optional<Fold>> fold(slot_count);
  folded_ops.clear();
  folded_terms.clear();
  for (const Operation& op : ops) {
    if (op.code == Code::scale && !needed[op.out] && !read_by_other[op.out]) {
      fold[op.out] = Fold{op.a, op.c};
      continue;
    }
    Operation copy = op;
    if (op.code == Code::sum) {
      copy.begin = static_cast<std::uint32_t>(folded_terms.size());
      for (std::uint32_t k = op.begin; k < op.end; ++k) {
        Term term = terms[k];
        if (fold[term.slot]) term = Term{fold[term.slot]->slot, term.coefficient * fold[term.slot]->coefficient};
        folded_terms.push_back(term);
      }
      copy.end = static_cast<std::uint32_t>(folded_terms.size());
    }
    folded_ops.push_back(copy);
  }
}

}  // namespace twomr::sim
