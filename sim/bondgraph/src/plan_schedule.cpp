// Scheduling: the operations of a plan in an order where each reads only slots already written.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

// Each slot has one writer: the index in `pending` of the operation that writes it.
std::vector<std::int64_t> writers(const BondGraph& graph, const std::vector<PendingOp>& pending, std::size_t slots) {
  const auto& elements = graph.elements();
  std::vector<std::int64_t> writer(slots, -1);
  for (std::size_t n = 0; n < pending.size(); ++n) {
    const std::uint32_t out = pending[n].op.out;
    if (writer[out] != -1) {
      const auto& a = elements[pending[static_cast<std::size_t>(writer[out])].element].name;
      const auto& b = elements[pending[n].element].name;
      throw CausalityError(CausalityError::Kind::conflict, {a, b}, "",
                           "'" + a + "' and '" + b + "' both compute the same variable");
    }
    writer[out] = static_cast<std::int64_t>(n);
  }
  return writer;
}

// The operations left unscheduled wait on one another: an algebraic loop through a modulating
// signal, which causality assignment does not follow. Names the elements involved and the first
// junction among them.
[[noreturn]] void throw_algebraic_loop(const BondGraph& graph, const std::vector<PendingOp>& pending,
                                       const std::vector<bool>& done) {
  std::vector<std::string> involved;
  std::string list;
  for (std::size_t n = 0; n < pending.size(); ++n) {
    if (done[n]) continue;
    const std::string& name = graph.elements()[pending[n].element].name;
    if (std::find(involved.begin(), involved.end(), name) == involved.end()) {
      involved.push_back(name);
      list += (list.empty() ? "'" : ", '") + name + "'";
    }
  }
  std::string junction;
  for (const auto& name : involved) {
    const ElementKind kind = graph.element(name).kind;
    if (kind == ElementKind::Zero || kind == ElementKind::One) {
      junction = name;
      break;
    }
  }
  throw CausalityError(CausalityError::Kind::algebraic_loop, involved, junction,
                       "algebraic loop through a modulating signal among " + list);
}

}  // namespace

// Each slot has one writer; an operation is ready once all it reads is written, and ready
// operations are taken in the order they became ready (first in, first out).
void CompiledBondGraph::Plan::schedule(std::vector<plan::PendingOp>& pending) {
  const auto& elements = graph.elements();
  const std::vector<std::int64_t> writer = writers(graph, pending, slot_count);
  std::vector<std::vector<std::size_t>> readers(slot_count);
  std::vector<std::size_t> missing(pending.size(), 0);
  for (std::size_t n = 0; n < pending.size(); ++n) {
    for (std::uint32_t r : pending[n].reads) {
      if (writer[r] == -1) {
        throw CausalityError(CausalityError::Kind::conflict, {elements[pending[n].element].name}, "",
                             "'" + elements[pending[n].element].name + "' reads a variable nothing computes");
      }
      readers[r].push_back(n);
      ++missing[n];
    }
  }
  std::vector<std::size_t> ready;
  for (std::size_t n = 0; n < pending.size(); ++n) {
    if (missing[n] == 0) ready.push_back(n);
  }
  std::vector<bool> done(pending.size(), false);
  for (std::size_t head = 0; head < ready.size(); ++head) {
    const std::size_t n = ready[head];
    done[n] = true;
    plan::PendingOp& p = pending[n];
    p.op.begin = static_cast<std::uint32_t>(terms.size());
    terms.insert(terms.end(), p.terms.begin(), p.terms.end());
    p.op.end = static_cast<std::uint32_t>(terms.size());
    ops.push_back(p.op);
    for (std::size_t r : readers[p.op.out]) {
      if (--missing[r] == 0) ready.push_back(r);
    }
  }
  if (ops.size() != pending.size()) throw_algebraic_loop(graph, pending, done);
}

}  // namespace twomr::sim
