// Lowering: a scheduled plan as byte code (plan_records.hpp), in batches of independent
// operations of one kind.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

// An operation of the plan as the lowering schedules it.
struct Node {
  BatchKind kind;
  std::size_t op;
  std::vector<Term> terms;  // sum: the terms kept
  std::vector<std::uint32_t> reads;
};

// The nodes of the operations that remain in a program. Hoisted operations are dropped, and so
// are sum terms that read a constant zero: k * (+-0) is +-0 for a finite k, and a sum, which
// starts from +0, is never -0, so adding +-0 leaves it unchanged bit for bit.
std::vector<Node> program_nodes(const std::vector<Operation>& plan, const std::vector<Term>& plan_terms,
                                const std::vector<bool>& zero_constant) {
  std::vector<Node> nodes;
  for (std::size_t n = 0; n < plan.size(); ++n) {
    const Operation& op = plan[n];
    Node node{BatchKind::state, n, {}, {}};
    switch (op.code) {
      case Code::constant: continue;
      case Code::state: node.kind = BatchKind::state; break;
      case Code::scale: node.kind = BatchKind::scale; node.reads = {op.a}; break;
      case Code::mul: node.kind = BatchKind::mul; node.reads = {op.a, op.m}; break;
      case Code::div: node.kind = BatchKind::div; node.reads = {op.a, op.m}; break;
      case Code::law: node.kind = BatchKind::law; node.reads = {op.a}; break;
      case Code::signal:
        if (op.source == Source::input) continue;
        node.kind = BatchKind::signal;
        if (op.source == Source::slot) node.reads = {op.a};
        break;
      case Code::sum:
        node.kind = BatchKind::sum;
        for (std::uint32_t k = op.begin; k < op.end; ++k) {
          const Term& term = plan_terms[k];
          if (zero_constant[term.slot] && std::isfinite(term.coefficient)) continue;
          node.terms.push_back(term);
          node.reads.push_back(term.slot);
        }
        break;
    }
    nodes.push_back(std::move(node));
  }
  return nodes;
}

// Writes records into a program.
class Emitter {
 public:
  Emitter(Program& program, const std::vector<Operation>& plan, const std::vector<Law>& laws)
      : program_(program), plan_(plan), laws_(laws) {}

  void header(BatchKind kind, std::size_t count) {
    program_.append(BatchHeader{.kind = kind, .count = static_cast<std::uint32_t>(count)});
  }

  // The record of a node of a state, scale, mul, div, signal, law or sum batch (a sine and a
  // cosine paired into a sincos record: sin_cos).
  void record(const Node& node) {
    const Operation& op = plan_[node.op];
    switch (node.kind) {
      case BatchKind::state:
      case BatchKind::scale:
        program_.append(UnaryRecord{.out = op.out, .a = op.a, .c = op.c});
        break;
      case BatchKind::mul:
      case BatchKind::div:
        program_.append(BinaryRecord{.out = op.out, .a = op.a, .m = op.m, .c = op.c});
        break;
      case BatchKind::signal:
        program_.append(SignalRecord{
            .out = op.out, .a = op.a, .source = op.source, .function = op.function, .c = op.c, .offset = op.offset});
        break;
      case BatchKind::law: law_record(op); break;
      default: sum_record(op, node.terms); break;
    }
  }

  // A sine and a cosine of the same argument.
  void sin_cos(const Node& sine_node, const Node& cosine_node) {
    const Operation& sine = plan_[sine_node.op];
    const Operation& cosine = plan_[cosine_node.op];
    program_.append(SinCosRecord{.out_sin = sine.out,
                                 .out_cos = cosine.out,
                                 .a = sine.a,
                                 .source = sine.source,
                                 .c_sin = sine.c,
                                 .offset_sin = sine.offset,
                                 .c_cos = cosine.c,
                                 .offset_cos = cosine.offset});
  }

 private:
  void law_record(const Operation& op) {
    const Law& law = laws_[op.m];
    double scale = law.saturation, dscale = law.saturation * law.sharpness;
    if (law.kind == LawKind::atan) {
      // The same products, in the same order, as saturation * (2/pi) * atan(sharpness * f)
      // and saturation * (2/pi) * sharpness / (1 + (sharpness * f)^2).
      scale = law.saturation * (2.0 / std::numbers::pi);
      dscale = law.saturation * (2.0 / std::numbers::pi) * law.sharpness;
    }
    program_.append(LawRecord{.out = op.out,
                              .a = op.a,
                              .kind = law.kind,
                              .law = op.m,
                              .sign = op.c,
                              .sharpness = law.sharpness,
                              .scale = scale,
                              .dscale = dscale});
  }

  void sum_record(const Operation& op, const std::vector<Term>& terms) {
    const std::size_t n = terms.size();
    const std::size_t at = program_.record(sum_size(n));
    program_.put(at, SumHeader{.out = op.out, .count = static_cast<std::uint32_t>(n)});
    for (std::size_t k = 0; k < n; ++k) {
      program_.put(at + sum_slot_at(k), terms[k].slot);
      program_.put(at + sum_coefficient_at(n, k), terms[k].coefficient);
    }
  }

  Program& program_;
  const std::vector<Operation>& plan_;
  const std::vector<Law>& laws_;
};

}  // namespace

// The nodes are list-scheduled: of the operations whose inputs are all written, those of the kind
// with the most of them form the next batch, in their order in the plan. Operations of one batch
// never read each other, and each reads only slots written before it, so the values are those of
// the plan operation by operation.
plan::Program CompiledBondGraph::Plan::lower(const std::vector<plan::Operation>& plan,
                                             const std::vector<plan::Term>& plan_terms) const {
  using namespace twomr::sim::plan;
  std::vector<bool> zero_constant(slot_count, false);
  for (const HoistedConstant& c : hoisted_constants) zero_constant[c.slot] = c.value == 0.0;
  // An eliminated element's stand-in is zero only for the dynamics: evaluate() writes its true
  // value there for a second pass, which must reach every sum that reads it.
  for (std::size_t k = 0; k < null_source.size(); ++k) {
    if (!null_source[k]) continue;
    const std::size_t b = graph.bonds_of(k).front();
    zero_constant[graph.elements()[k].kind == ElementKind::Se ? effort_slot[b] : flow_slot[b]] = false;
  }
  const std::vector<Node> nodes = program_nodes(plan, plan_terms, zero_constant);

  std::vector<std::int64_t> writer(slot_count, -1);
  for (std::size_t n = 0; n < nodes.size(); ++n) writer[plan[nodes[n].op].out] = static_cast<std::int64_t>(n);
  std::vector<std::vector<std::size_t>> readers(nodes.size());
  std::vector<std::size_t> missing(nodes.size(), 0);
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    for (std::uint32_t r : nodes[n].reads) {
      if (writer[r] < 0) continue;  // hoisted, or (folded plan) never read before it is written
      readers[static_cast<std::size_t>(writer[r])].push_back(n);
      ++missing[n];
    }
  }
  std::vector<std::size_t> ready[kScheduledKinds];
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    if (missing[n] == 0) ready[static_cast<std::size_t>(nodes[n].kind)].push_back(n);
  }
  Program program;
  Emitter emit(program, plan, laws);
  for (std::size_t scheduled = 0; scheduled < nodes.size();) {
    std::size_t best = 0;
    for (std::size_t k = 1; k < kScheduledKinds; ++k) {
      if (ready[k].size() > ready[best].size()) best = k;
    }
    std::vector<std::size_t> batch = std::move(ready[best]);
    ready[best].clear();
    std::sort(batch.begin(), batch.end());
    if (static_cast<BatchKind>(best) == BatchKind::sum) {
      // One batch per number of terms; the sums of a batch are independent, so their order is free.
      std::stable_sort(batch.begin(), batch.end(),
                       [&](std::size_t a, std::size_t b) { return nodes[a].terms.size() < nodes[b].terms.size(); });
      for (std::size_t first = 0; first < batch.size();) {
        const std::size_t n = nodes[batch[first]].terms.size();
        std::size_t last = first;
        while (last < batch.size() && nodes[batch[last]].terms.size() == n) ++last;
        emit.header(sum_batch_kind(n), last - first);
        for (std::size_t k = first; k < last; ++k) emit.record(nodes[batch[k]]);
        first = last;
      }
    } else if (static_cast<BatchKind>(best) == BatchKind::signal) {
      // A sine and a cosine of the same source become one sincos record; the rest stay signals.
      std::vector<std::size_t> single, pairs;
      std::vector<bool> paired(batch.size(), false);
      for (std::size_t i = 0; i < batch.size(); ++i) {
        const Operation& a = plan[nodes[batch[i]].op];
        if (paired[i] || a.function != Signal::Function::sin) continue;
        for (std::size_t j = 0; j < batch.size(); ++j) {
          const Operation& b = plan[nodes[batch[j]].op];
          if (!paired[j] && b.function == Signal::Function::cos && b.source == a.source &&
              (a.source == Source::time || b.a == a.a)) {
            paired[i] = paired[j] = true;
            pairs.push_back(batch[i]);
            pairs.push_back(batch[j]);
            break;
          }
        }
      }
      for (std::size_t i = 0; i < batch.size(); ++i) {
        if (!paired[i]) single.push_back(batch[i]);
      }
      if (!pairs.empty()) {
        emit.header(BatchKind::sincos, pairs.size() / 2);
        for (std::size_t k = 0; k < pairs.size(); k += 2) emit.sin_cos(nodes[pairs[k]], nodes[pairs[k + 1]]);
      }
      if (!single.empty()) {
        emit.header(BatchKind::signal, single.size());
        for (std::size_t n : single) emit.record(nodes[n]);
      }
    } else if (static_cast<BatchKind>(best) == BatchKind::law) {
      // One batch per kind of law.
      auto law_kind = [&](std::size_t n) { return laws[plan[nodes[n].op].m].kind; };
      std::stable_sort(batch.begin(), batch.end(), [&](std::size_t a, std::size_t b) {
        return static_cast<int>(law_kind(a)) < static_cast<int>(law_kind(b));
      });
      for (std::size_t first = 0; first < batch.size();) {
        const LawKind kind = law_kind(batch[first]);
        std::size_t last = first;
        while (last < batch.size() && law_kind(batch[last]) == kind) ++last;
        emit.header(kind == LawKind::atan            ? BatchKind::law_atan
                    : kind == LawKind::tanh          ? BatchKind::law_tanh
                    : kind == LawKind::hunt_crossley ? BatchKind::law_hunt_crossley
                    : kind == LawKind::one_sided_power ? BatchKind::law_power
                                                       : BatchKind::law_custom,
                    last - first);
        for (std::size_t k = first; k < last; ++k) emit.record(nodes[batch[k]]);
        first = last;
      }
    } else {
      emit.header(static_cast<BatchKind>(best), batch.size());
      for (std::size_t n : batch) emit.record(nodes[n]);
    }
    scheduled += batch.size();
    for (std::size_t n : batch) {
      for (std::size_t r : readers[n]) {
        if (--missing[r] == 0) ready[static_cast<std::size_t>(nodes[r].kind)].push_back(r);
      }
    }
  }
  return program;
}

}  // namespace twomr::sim
