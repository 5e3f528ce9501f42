// Compilation of a causal bond graph into a flat evaluation plan.
//
// Every effort and flow becomes a slot of one value array; variables that a junction makes equal
// (the efforts at a 0-junction, the flows at a 1-junction) share one slot, so junctions cost only
// their sum. Each slot is written by exactly one operation, and the operations are sorted so that
// each reads only slots already written. The same plan runs on doubles (rhs) and on dual numbers
// (one Jacobian column per pass, forward-mode differentiation).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "bond_graph_internal.hpp"
#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim {
namespace {

// Forward-mode dual number: value and derivative along one direction.
struct Dual {
  double v = 0;
  double d = 0;
};
inline Dual operator+(Dual a, Dual b) { return {a.v + b.v, a.d + b.d}; }
inline Dual operator*(Dual a, Dual b) { return {a.v * b.v, a.d * b.v + a.v * b.d}; }
inline Dual operator*(double c, Dual a) { return {c * a.v, c * a.d}; }
inline Dual operator/(Dual a, Dual b) { return {a.v / b.v, (a.d * b.v - a.v * b.d) / (b.v * b.v)}; }
inline double value_of(double a) { return a; }
inline double value_of(Dual a) { return a.v; }

enum class Code : std::uint8_t { constant, state, scale, sum, signal, mul, div, law };
enum class Source : std::uint8_t { time, input, state, slot };

struct Term {
  std::uint32_t slot;
  double coefficient;
};

struct Operation {
  Code code = Code::constant;
  std::uint32_t out = 0;
  std::uint32_t a = 0;      // input slot / state index / signal source index
  std::uint32_t m = 0;      // modulus slot (mul, div); law index (law)
  std::uint32_t begin = 0;  // terms of a sum
  std::uint32_t end = 0;
  double c = 1;             // coefficient; signal gain
  double offset = 0;        // signal offset
  Source source = Source::slot;
  Signal::Function function = Signal::Function::linear;
};

struct Law {
  ResistorLaw::Kind kind;
  double saturation = 0;
  double sharpness = 0;
  std::shared_ptr<const detail::CustomLaw> custom;
};

struct Derivative {
  std::uint32_t state;
  std::uint32_t slot;
  double sign;
};

struct PowerTerm {
  std::uint32_t effort_slot;
  std::uint32_t flow_slot;
  double sign;
};

template <class T>
T apply_function(Signal::Function f, T x) {
  if constexpr (std::is_same_v<T, double>) {
    switch (f) {
      case Signal::Function::linear: return x;
      case Signal::Function::sin: return std::sin(x);
      case Signal::Function::cos: return std::cos(x);
    }
    return x;
  } else {
    switch (f) {
      case Signal::Function::linear: return x;
      case Signal::Function::sin: return {std::sin(x.v), std::cos(x.v) * x.d};
      case Signal::Function::cos: return {std::cos(x.v), -std::sin(x.v) * x.d};
    }
    return x;
  }
}

}  // namespace

// A plan as it runs: batches of operations of one kind, none of which reads another's result, so
// that each batch is a tight loop (no dispatch per operation). The batches are one byte stream,
// walked by one pointer: a header (kind, count), then `count` records of that kind. Every record
// is a multiple of 8 bytes, its doubles 8-byte aligned:
//   state, scale   u32 out, u32 a, f64 c                          v[out] = c * x[a] | c * v[a]
//   mul, div       u32 out, u32 a, u32 m, pad, f64 c               c * (v[m] * v[a]) | c * (v[a] / v[m])
//   sum of n       u32 out, u32 n, n x u32 slot (padded to 8), n x f64 coefficient
//                  v[out] = sum of coefficient * v[slot], in order, from +0
//   signal         u32 out, u32 a, u8 source, u8 function, pad, f64 c, f64 offset
//   sincos         u32 out_sin, u32 out_cos, u32 a, u8 source, pad, f64 c_sin, f64 offset_sin,
//                  f64 c_cos, f64 offset_cos: the two signals of one source, one sincos evaluation
//   law            u32 out, u32 a, u8 kind, pad, u32 law, f64 sign, f64 sharpness, f64 scale, f64 dscale
// Sums of one batch are grouped by their number of terms (sum1 .. sum4 run unrolled), laws by
// their kind.
// Constants and signals of inputs are not in it: they change only when an instance is created or
// its inputs are set, and are written into the instance's values then (see hoisted_*).
namespace {

// law is scheduled as one kind and emitted as law_atan, law_tanh or law_custom batches; signal as
// signal and sincos (a sine and a cosine of one source) batches.
enum class BatchKind : std::uint8_t {
  state, scale, mul, div, signal, law, sum, sum1, sum2, sum3, sum4, law_atan, law_tanh, law_custom, sincos
};
constexpr std::size_t kScheduledKinds = static_cast<std::size_t>(BatchKind::sum) + 1;

constexpr std::size_t kUnarySize = 16, kBinarySize = 24, kSignalSize = 32, kSinCosSize = 48, kLawSize = 48;
constexpr std::size_t sum_coefficients_at(std::size_t n) { return 8 + 8 * ((n + 1) / 2); }
constexpr std::size_t sum_size(std::size_t n) { return sum_coefficients_at(n) + 8 * n; }

template <class U>
inline U load(const std::byte* p) {
  U u;
  std::memcpy(&u, p, sizeof u);
  return u;
}

struct Program {
  std::vector<std::byte> code;

  template <class U>
  void put(std::size_t at, U value) {
    if (code.size() < at + sizeof value) code.resize(at + sizeof value);
    std::memcpy(code.data() + at, &value, sizeof value);
  }
  // Appends a zeroed record of `size` bytes and returns its offset.
  std::size_t record(std::size_t size) {
    const std::size_t at = code.size();
    code.resize(at + size);
    return at;
  }
};

struct HoistedConstant {
  std::uint32_t slot;
  double value;
};

struct HoistedSignal {  // v[slot] = gain * function(inputs[input]) + offset
  std::uint32_t slot;
  std::uint32_t input;
  Signal::Function function;
  double gain;
  double offset;
};

template <class T>
T signal_value(const HoistedSignal& s, T input) {
  return s.gain * apply_function(s.function, input) + T{s.offset};
}

}  // namespace

// The immutable part of a compiled graph: what every instance running the graph shares.
struct CompiledBondGraph::Plan {
  BondGraph graph;
  std::vector<EffortSetter> causality;
  CompileOptions options;

  // Compilation: every effort and flow, scheduled (ops), and the same with scalings folded into
  // the junction sums that read them (folded_ops, fold_scalings), which leaves the folded slots
  // unwritten. Both are lowered into Programs; the folded ones are then dropped, the full ones
  // kept for flow probes.
  std::vector<Operation> ops;
  std::vector<Term> terms;
  std::vector<Operation> folded_ops;
  std::vector<Term> folded_terms;
  std::size_t operation_count = 0, folded_operation_count = 0;

  Program full;    // what evaluate() runs
  Program folded;  // what rhs() and jacobian() run
  std::vector<HoistedConstant> hoisted_constants;
  std::vector<HoistedSignal> hoisted_signals;
  std::vector<Law> laws;
  std::vector<Derivative> derivatives;
  std::vector<PowerTerm> supplied, dissipated;
  std::vector<std::uint32_t> effort_slot, flow_slot;  // per bond
  std::vector<std::string> state_names;
  std::vector<std::size_t> state_element;  // element index per dynamic state
  std::vector<double> stored_energy_weight;  // 1/(2*I) or 1/(2*C) per dynamic state, 0 for FI
  std::size_t dynamic_states = 0;
  std::optional<std::size_t> supplied_index, dissipated_index;
  std::size_t input_count = 0;
  std::size_t slot_count = 0;

  template <class T>
  void run(const Program& program, double t, const T* x, T* v, T* xdot, T& supplied_power,
           T& dissipated_power) const;
  // The batches of a program alone: the values of its slots, no derivatives or powers.
  template <class T>
  void run_batches(const Program& program, double t, const T* x, T* v) const;
  template <ResistorLaw::Kind L, class T>
  const std::byte* run_laws(const std::byte* pc, std::uint32_t count, T* v) const;
  void compile();
  void fold_scalings();
  Program lower(const std::vector<Operation>& plan, const std::vector<Term>& plan_terms) const;
};

// What one instance owns: its inputs and the values of its last evaluation (the hoisted slots
// always hold their current values).
struct CompiledBondGraph::Impl {
  std::shared_ptr<const Plan> plan;
  std::vector<double> inputs;
  std::vector<double> values;
  double last_supplied = 0, last_dissipated = 0;
};

// f(n), f(n - 1), ..., f(1): the first n - 16 calls in a loop, the last (up to) 16 unrolled, so
// that f addresses its item at a constant offset from the end of an array.
template <class F>
[[gnu::always_inline]] inline void for_each_from_end(std::size_t n, F&& f) {
  for (; n > 16; --n) f(n);
  switch (n) {
    case 16: f(16); [[fallthrough]];
    case 15: f(15); [[fallthrough]];
    case 14: f(14); [[fallthrough]];
    case 13: f(13); [[fallthrough]];
    case 12: f(12); [[fallthrough]];
    case 11: f(11); [[fallthrough]];
    case 10: f(10); [[fallthrough]];
    case 9: f(9); [[fallthrough]];
    case 8: f(8); [[fallthrough]];
    case 7: f(7); [[fallthrough]];
    case 6: f(6); [[fallthrough]];
    case 5: f(5); [[fallthrough]];
    case 4: f(4); [[fallthrough]];
    case 3: f(3); [[fallthrough]];
    case 2: f(2); [[fallthrough]];
    case 1: f(1); [[fallthrough]];
    default: break;
  }
}

// `count` sums of K terms each, unrolled; K = 0: any number, read from the record.
template <std::uint32_t K, class T>
inline const std::byte* run_sums(const std::byte* pc, std::uint32_t count, T* v) {
  for (std::uint32_t i = 0; i < count; ++i) {
    T acc{};
    if constexpr (K > 0) {
      constexpr std::size_t coefficients = sum_coefficients_at(K);
      [&]<std::size_t... k>(std::index_sequence<k...>) {
        ((acc = acc + load<double>(pc + coefficients + 8 * k) * v[load<std::uint32_t>(pc + 8 + 4 * k)]), ...);
      }(std::make_index_sequence<K>{});
      v[load<std::uint32_t>(pc)] = acc;
      pc += sum_size(K);
    } else {
      // Any number of terms, in order, addressed from the ends of the slots and coefficients.
      const std::uint32_t n = load<std::uint32_t>(pc + 4);
      const std::byte* slot = pc + 8 + 4 * std::size_t{n};
      const std::byte* coefficient = pc + sum_coefficients_at(n) + 8 * std::size_t{n};
      for_each_from_end(n, [&](std::size_t k) __attribute__((always_inline)) {  // the k-th term from the end
        acc = acc + load<double>(coefficient - 8 * k) * v[load<std::uint32_t>(slot - 4 * k)];
      });
      v[load<std::uint32_t>(pc)] = acc;
      pc += sum_size(n);
    }
  }
  return pc;
}

// `count` resistors with laws of kind L: e = phi(s*f), the law applied to the flow into the
// resistor (s, the sign, is +-1).
template <ResistorLaw::Kind L, class T>
inline const std::byte* CompiledBondGraph::Plan::run_laws(const std::byte* pc, std::uint32_t count, T* v) const {
  for (std::uint32_t i = 0; i < count; ++i, pc += kLawSize) {
    const T f = load<double>(pc + 16) * v[load<std::uint32_t>(pc + 4)];
    const double fv = value_of(f);
    const double sharpness = load<double>(pc + 24), scale = load<double>(pc + 32);
    T& out = v[load<std::uint32_t>(pc)];
    if constexpr (std::is_same_v<T, double>) {
      if constexpr (L == ResistorLaw::Kind::atan) {
        out = scale * std::atan(sharpness * fv);
      } else if constexpr (L == ResistorLaw::Kind::tanh) {
        out = scale * std::tanh(sharpness * fv);
      } else {
        out = laws[load<std::uint32_t>(pc + 12)].custom->phi(fv);
      }
    } else {
      const double dscale = load<double>(pc + 40);
      double phi = 0, dphi = 0;
      if constexpr (L == ResistorLaw::Kind::atan) {
        const double kf = sharpness * fv;
        phi = scale * std::atan(kf);
        dphi = dscale / (1.0 + kf * kf);
      } else if constexpr (L == ResistorLaw::Kind::tanh) {
        const double th = std::tanh(sharpness * fv);
        phi = scale * th;
        dphi = dscale * (1.0 - th * th);
      } else {
        const detail::CustomLaw& custom = *laws[load<std::uint32_t>(pc + 12)].custom;
        phi = custom.phi(fv);
        dphi = custom.dphi_df(fv);
      }
      out = Dual{phi, dphi * f.d};
    }
  }
  return pc;
}

template <class T>
void CompiledBondGraph::Plan::run_batches(const Program& program, double t, const T* x, T* v) const {
  const std::byte* pc = program.code.data();
  const std::byte* const end = pc + program.code.size();
  while (pc != end) {
    const auto kind = load<BatchKind>(pc);
    const auto count = load<std::uint32_t>(pc + 4);
    pc += 8;
    switch (kind) {
      case BatchKind::state:
        for (std::uint32_t i = 0; i < count; ++i, pc += kUnarySize) {
          v[load<std::uint32_t>(pc)] = load<double>(pc + 8) * x[load<std::uint32_t>(pc + 4)];
        }
        break;
      case BatchKind::scale:
        for (std::uint32_t i = 0; i < count; ++i, pc += kUnarySize) {
          v[load<std::uint32_t>(pc)] = load<double>(pc + 8) * v[load<std::uint32_t>(pc + 4)];
        }
        break;
      case BatchKind::mul:
        for (std::uint32_t i = 0; i < count; ++i, pc += kBinarySize) {
          v[load<std::uint32_t>(pc)] =
              load<double>(pc + 16) * (v[load<std::uint32_t>(pc + 8)] * v[load<std::uint32_t>(pc + 4)]);
        }
        break;
      case BatchKind::div:
        for (std::uint32_t i = 0; i < count; ++i, pc += kBinarySize) {
          v[load<std::uint32_t>(pc)] =
              load<double>(pc + 16) * (v[load<std::uint32_t>(pc + 4)] / v[load<std::uint32_t>(pc + 8)]);
        }
        break;
      case BatchKind::sum1: pc = run_sums<1>(pc, count, v); break;
      case BatchKind::sum2: pc = run_sums<2>(pc, count, v); break;
      case BatchKind::sum3: pc = run_sums<3>(pc, count, v); break;
      case BatchKind::sum4: pc = run_sums<4>(pc, count, v); break;
      case BatchKind::sum: pc = run_sums<0>(pc, count, v); break;
      case BatchKind::signal:
        for (std::uint32_t i = 0; i < count; ++i, pc += kSignalSize) {
          const std::uint32_t a = load<std::uint32_t>(pc + 4);
          T s{};
          switch (load<Source>(pc + 8)) {
            case Source::time: s = T{t}; break;
            case Source::state: s = x[a]; break;
            case Source::slot: s = v[a]; break;
            case Source::input: break;  // hoisted
          }
          v[load<std::uint32_t>(pc)] =
              load<double>(pc + 16) * apply_function(load<Signal::Function>(pc + 9), s) + T{load<double>(pc + 24)};
        }
        break;
      case BatchKind::sincos:
        for (std::uint32_t i = 0; i < count; ++i, pc += kSinCosSize) {
          const std::uint32_t a = load<std::uint32_t>(pc + 8);
          T s{};
          switch (load<Source>(pc + 12)) {
            case Source::time: s = T{t}; break;
            case Source::state: s = x[a]; break;
            case Source::slot: s = v[a]; break;
            case Source::input: break;  // hoisted
          }
          // Adjacent sin and cos of one argument: the compiler makes them one sincos call, whose
          // results are those of sin and cos.
          const T sine = apply_function(Signal::Function::sin, s);
          const T cosine = apply_function(Signal::Function::cos, s);
          v[load<std::uint32_t>(pc)] = load<double>(pc + 16) * sine + T{load<double>(pc + 24)};
          v[load<std::uint32_t>(pc + 4)] = load<double>(pc + 32) * cosine + T{load<double>(pc + 40)};
        }
        break;
      case BatchKind::law_atan: pc = run_laws<ResistorLaw::Kind::atan>(pc, count, v); break;
      case BatchKind::law_tanh: pc = run_laws<ResistorLaw::Kind::tanh>(pc, count, v); break;
      case BatchKind::law_custom: pc = run_laws<ResistorLaw::Kind::custom>(pc, count, v); break;
      case BatchKind::law: break;  // only a scheduling kind
    }
  }
}

template <class T>
void CompiledBondGraph::Plan::run(const Program& program, double t, const T* x, T* v, T* xdot,
                                  T& supplied_power, T& dissipated_power) const {
  run_batches(program, t, x, v);
  const Derivative* derivatives_end = derivatives.data() + derivatives.size();
  for_each_from_end(derivatives.size(), [&](std::size_t k) __attribute__((always_inline)) {
    const Derivative& d = derivatives_end[-static_cast<std::ptrdiff_t>(k)];
    xdot[d.state] = d.sign * v[d.slot];
  });
  T sup{}, dis{};
  const PowerTerm* supplied_end = supplied.data() + supplied.size();
  for_each_from_end(supplied.size(), [&](std::size_t k) __attribute__((always_inline)) {
    const PowerTerm& p = supplied_end[-static_cast<std::ptrdiff_t>(k)];
    sup = sup + p.sign * (v[p.effort_slot] * v[p.flow_slot]);
  });
  const PowerTerm* dissipated_end = dissipated.data() + dissipated.size();
  for_each_from_end(dissipated.size(), [&](std::size_t k) __attribute__((always_inline)) {
    const PowerTerm& p = dissipated_end[-static_cast<std::ptrdiff_t>(k)];
    dis = dis + p.sign * (v[p.effort_slot] * v[p.flow_slot]);
  });
  supplied_power = sup;
  dissipated_power = dis;
  if (supplied_index) xdot[*supplied_index] = sup;
  if (dissipated_index) xdot[*dissipated_index] = dis;
}

namespace {

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::uint32_t a, std::uint32_t b) { parent[find(a)] = find(b); }
};

// An operation before scheduling, with the element that owns it and the slots it reads.
struct PendingOp {
  Operation op;
  std::vector<Term> terms;
  std::vector<std::uint32_t> reads;
  std::size_t element;
};

}  // namespace

void CompiledBondGraph::Plan::compile() {
  const auto& elements = graph.elements();
  const auto& bonds = graph.bonds();
  const std::size_t B = bonds.size();

  // Variables: effort of bond b is b, flow is B + b. Junctions make some of them one slot.
  UnionFind uf(2 * B);
  for (std::size_t k = 0; k < elements.size(); ++k) {
    const ElementKind kind = elements[k].kind;
    if (kind != ElementKind::Zero && kind != ElementKind::One) continue;
    const auto& attached = graph.bonds_of(k);
    const std::uint32_t offset = kind == ElementKind::Zero ? 0 : static_cast<std::uint32_t>(B);
    for (std::size_t n = 1; n < attached.size(); ++n) {
      uf.unite(offset + static_cast<std::uint32_t>(attached[n]), offset + static_cast<std::uint32_t>(attached[0]));
    }
  }
  std::vector<std::uint32_t> slot_of_root(2 * B, UINT32_MAX);
  slot_count = 0;
  auto slot = [&](std::uint32_t variable) {
    const std::uint32_t root = uf.find(variable);
    if (slot_of_root[root] == UINT32_MAX) slot_of_root[root] = static_cast<std::uint32_t>(slot_count++);
    return slot_of_root[root];
  };
  effort_slot.resize(B);
  flow_slot.resize(B);
  for (std::size_t b = 0; b < B; ++b) {
    effort_slot[b] = slot(static_cast<std::uint32_t>(b));
    flow_slot[b] = slot(static_cast<std::uint32_t>(B + b));
  }

  // States, in element order.
  std::vector<std::int64_t> state_of_element(elements.size(), -1);
  for (std::size_t k = 0; k < elements.size(); ++k) {
    const ElementKind kind = elements[k].kind;
    if (kind == ElementKind::I || kind == ElementKind::C || kind == ElementKind::FI) {
      state_of_element[k] = static_cast<std::int64_t>(state_names.size());
      state_names.push_back(elements[k].name);
      state_element.push_back(k);
      stored_energy_weight.push_back(kind == ElementKind::FI ? 0.0 : 0.5 / elements[k].value);
    }
  }
  dynamic_states = state_names.size();
  if (options.track_energy) {
    supplied_index = state_names.size();
    state_names.push_back("energy.supplied");
    dissipated_index = state_names.size();
    state_names.push_back("energy.dissipated");
  }
  input_count = graph.inputs().size();

  std::vector<PendingOp> pending;
  std::map<std::tuple<int, std::string, int, double, double>, std::uint32_t> modulus_slots;
  auto emit = [&](std::size_t element, Operation op, std::vector<std::uint32_t> reads, std::vector<Term> t = {}) {
    pending.push_back(PendingOp{op, std::move(t), std::move(reads), element});
  };
  auto is_to = [&](std::size_t b, std::size_t k) { return bonds[b].to == elements[k].name; };
  // k computes the effort of bond b under the assigned causality.
  auto sets_effort = [&](std::size_t b, std::size_t k) {
    return (causality[b] == EffortSetter::to) == is_to(b, k);
  };
  auto signal_op = [&](std::size_t k, const Signal& s, std::uint32_t out) {
    Operation op;
    op.code = Code::signal;
    op.out = out;
    op.c = s.gain;
    op.offset = s.offset;
    op.function = s.function;
    std::vector<std::uint32_t> reads;
    switch (s.source) {
      case Signal::Source::time: op.source = Source::time; break;
      case Signal::Source::input: {
        op.source = Source::input;
        const auto& names = graph.inputs();
        op.a = static_cast<std::uint32_t>(std::find(names.begin(), names.end(), s.name) - names.begin());
        break;
      }
      case Signal::Source::state:
        op.source = Source::state;
        op.a = static_cast<std::uint32_t>(state_of_element[*graph.element_index(s.name)]);
        break;
      case Signal::Source::effort:
      case Signal::Source::flow: {
        op.source = Source::slot;
        const std::size_t b = *graph.bond_index(s.name);
        op.a = s.source == Signal::Source::effort ? effort_slot[b] : flow_slot[b];
        reads.push_back(op.a);
        break;
      }
    }
    emit(k, op, reads);
  };
  auto simple = [](Code code, std::uint32_t out, std::uint32_t a, double c) {
    Operation op;
    op.code = code;
    op.out = out;
    op.a = a;
    op.c = c;
    return op;
  };

  for (std::size_t k = 0; k < elements.size(); ++k) {
    const Element& e = elements[k];
    const auto& attached = graph.bonds_of(k);
    switch (e.kind) {
      case ElementKind::Se:
      case ElementKind::MSe:
      case ElementKind::Sf:
      case ElementKind::MSf: {
        const std::size_t b = attached[0];
        const bool effort = e.kind == ElementKind::Se || e.kind == ElementKind::MSe;
        const std::uint32_t out = effort ? effort_slot[b] : flow_slot[b];
        if (e.kind == ElementKind::Se || e.kind == ElementKind::Sf) {
          emit(k, simple(Code::constant, out, 0, e.value), {});
        } else {
          signal_op(k, e.signal, out);
        }
        supplied.push_back({effort_slot[b], flow_slot[b], is_to(b, k) ? -1.0 : 1.0});
        break;
      }
      case ElementKind::I:
      case ElementKind::C:
      case ElementKind::FI: {
        const std::size_t b = attached[0];
        const auto state = static_cast<std::uint32_t>(state_of_element[k]);
        const double s = is_to(b, k) ? 1.0 : -1.0;
        if (e.kind == ElementKind::I) {
          emit(k, simple(Code::state, flow_slot[b], state, 1.0 / e.value), {});
          derivatives.push_back({state, effort_slot[b], s});
        } else if (e.kind == ElementKind::C) {
          emit(k, simple(Code::state, effort_slot[b], state, 1.0 / e.value), {});
          derivatives.push_back({state, flow_slot[b], s});
        } else {
          emit(k, simple(Code::constant, effort_slot[b], 0, 0.0), {});
          derivatives.push_back({state, flow_slot[b], s});
        }
        break;
      }
      case ElementKind::R: {
        const std::size_t b = attached[0];
        const double s = is_to(b, k) ? 1.0 : -1.0;
        dissipated.push_back({effort_slot[b], flow_slot[b], s});
        if (sets_effort(b, k)) {
          if (e.law.kind == ResistorLaw::Kind::linear) {
            emit(k, simple(Code::scale, effort_slot[b], flow_slot[b], s * e.law.resistance), {flow_slot[b]});
          } else {
            Law law{e.law.kind, e.law.saturation, e.law.sharpness, nullptr};
            if (e.law.kind == ResistorLaw::Kind::custom) law.custom = detail::find_resistor_law(e.law.custom_name);
            Operation op = simple(Code::law, effort_slot[b], flow_slot[b], s);
            op.m = static_cast<std::uint32_t>(laws.size());
            laws.push_back(law);
            emit(k, op, {flow_slot[b]});
          }
        } else {
          if (e.law.resistance == 0) {
            throw CausalityError(CausalityError::Kind::conflict, {e.name}, "",
                                 "resistor '" + e.name + "' has zero resistance but is in effort-in causality "
                                 "(its flow would be effort/0)");
          }
          emit(k, simple(Code::scale, flow_slot[b], effort_slot[b], s / e.law.resistance), {effort_slot[b]});
        }
        break;
      }
      case ElementKind::TF:
      case ElementKind::MTF:
      case ElementKind::GY:
      case ElementKind::MGY: {
        const std::size_t in = is_to(attached[0], k) ? attached[0] : attached[1];
        const std::size_t out = in == attached[0] ? attached[1] : attached[0];
        const bool modulated = e.kind == ElementKind::MTF || e.kind == ElementKind::MGY;
        std::uint32_t mod = 0;
        // The gain of a modulus without offset is applied in the multiplication, so that moduli
        // that differ only by gain (cos(theta) and -cos(theta) in a rotation) share one
        // evaluation of the function.
        double gain = 1.0;
        if (modulated) {
          Signal base = e.signal;
          if (base.offset == 0 && base.gain != 0) {
            gain = base.gain;
            base.gain = 1.0;
          }
          const auto key = std::make_tuple(static_cast<int>(base.source), base.name, static_cast<int>(base.function),
                                           base.gain, base.offset);
          auto cached = modulus_slots.find(key);
          if (cached != modulus_slots.end()) {
            mod = cached->second;
          } else {
            mod = static_cast<std::uint32_t>(slot_count++);
            modulus_slots.emplace(key, mod);
            signal_op(k, base, mod);
          }
        }
        // y = n*x, or y = x/n, with n constant or from the modulus slot.
        auto times = [&](std::uint32_t y, std::uint32_t x) {
          if (!modulated) {
            emit(k, simple(Code::scale, y, x, e.value), {x});
          } else {
            Operation op = simple(Code::mul, y, x, gain);
            op.m = mod;
            emit(k, op, {x, mod});
          }
        };
        auto divided = [&](std::uint32_t y, std::uint32_t x) {
          if (!modulated) {
            emit(k, simple(Code::scale, y, x, 1.0 / e.value), {x});
          } else {
            Operation op = simple(Code::div, y, x, 1.0 / gain);
            op.m = mod;
            emit(k, op, {x, mod});
          }
        };
        if (e.kind == ElementKind::TF || e.kind == ElementKind::MTF) {
          // e_in = n e_out, f_out = n f_in
          if (sets_effort(out, k)) {
            divided(effort_slot[out], effort_slot[in]);
            divided(flow_slot[in], flow_slot[out]);
          } else {
            times(effort_slot[in], effort_slot[out]);
            times(flow_slot[out], flow_slot[in]);
          }
        } else {
          // e_in = r f_out, e_out = r f_in
          if (sets_effort(in, k)) {
            times(effort_slot[in], flow_slot[out]);
            times(effort_slot[out], flow_slot[in]);
          } else {
            divided(flow_slot[out], effort_slot[in]);
            divided(flow_slot[in], effort_slot[out]);
          }
        }
        break;
      }
      case ElementKind::Zero:
      case ElementKind::One: {
        // The junction computes the "other" variable of its deciding bond: the flow of the bond
        // that brings the effort into a 0-junction, the effort of the bond that brings the flow
        // into a 1-junction, from sum(s * variable) = 0.
        const bool zero = e.kind == ElementKind::Zero;
        std::size_t decider = attached[0];
        for (std::size_t b : attached) {
          if (sets_effort(b, k) != zero) decider = b;
        }
        const double s0 = is_to(decider, k) ? 1.0 : -1.0;
        std::vector<Term> sum_terms;
        std::vector<std::uint32_t> reads;
        for (std::size_t b : attached) {
          if (b == decider) continue;
          const double s = is_to(b, k) ? 1.0 : -1.0;
          const std::uint32_t var = zero ? flow_slot[b] : effort_slot[b];
          sum_terms.push_back({var, -s0 * s});
          reads.push_back(var);
        }
        Operation op;
        op.code = Code::sum;
        op.out = zero ? flow_slot[decider] : effort_slot[decider];
        emit(k, op, reads, std::move(sum_terms));
        break;
      }
    }
  }

  // Schedule: each slot has one writer; an operation is ready once all it reads is written.
  std::vector<std::int64_t> writer(slot_count, -1);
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
    PendingOp& p = pending[n];
    p.op.begin = static_cast<std::uint32_t>(terms.size());
    terms.insert(terms.end(), p.terms.begin(), p.terms.end());
    p.op.end = static_cast<std::uint32_t>(terms.size());
    ops.push_back(p.op);
    for (std::size_t r : readers[p.op.out]) {
      if (--missing[r] == 0) ready.push_back(r);
    }
  }
  if (ops.size() != pending.size()) {
    std::vector<std::string> involved;
    std::string list;
    for (std::size_t n = 0; n < pending.size(); ++n) {
      if (done[n]) continue;
      const std::string& name = elements[pending[n].element].name;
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
  fold_scalings();

  // Constants and signals of inputs leave the per-call plans: an instance writes them into its
  // values when it is created and when its inputs are set. Each slot has one writer, so nothing
  // else overwrites them.
  for (const Operation& op : ops) {
    if (op.code == Code::constant) {
      hoisted_constants.push_back({op.out, op.c});
    } else if (op.code == Code::signal && op.source == Source::input) {
      hoisted_signals.push_back({op.out, op.a, op.function, op.c, op.offset});
    }
  }
  operation_count = ops.size();
  folded_operation_count = folded_ops.size();
  full = lower(ops, terms);
  folded = lower(folded_ops, folded_terms);
  // ops and terms stay: flow probes are slices of them (a few kB per plan, which robots share).
  folded_ops = {};
  folded_terms = {};
}

// Lowers a scheduled plan into batches. Hoisted operations are dropped, and so are sum terms that
// read a constant zero: k * (+-0) is +-0 for a finite k, and a sum, which starts from +0, is never
// -0, so adding +-0 leaves it unchanged bit for bit. The rest is list-scheduled: of the operations
// whose inputs are all written, those of the kind with the most of them form the next batch, in
// their order in the plan. Operations of one batch never read each other, and each reads only
// slots written before it, so the values are those of the plan operation by operation.
Program CompiledBondGraph::Plan::lower(const std::vector<Operation>& plan, const std::vector<Term>& plan_terms) const {
  std::vector<bool> zero_constant(slot_count, false);
  for (const HoistedConstant& c : hoisted_constants) zero_constant[c.slot] = c.value == 0.0;
  struct Node {
    BatchKind kind;
    std::size_t op;
    std::vector<Term> terms;  // sum: the terms kept
    std::vector<std::uint32_t> reads;
  };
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
  auto header = [&](BatchKind kind, std::size_t count) {
    const std::size_t at = program.record(8);
    program.put(at, kind);
    program.put(at + 4, static_cast<std::uint32_t>(count));
  };
  auto emit = [&](const Node& node) {
    const Operation& op = plan[node.op];
    switch (node.kind) {
      case BatchKind::state:
      case BatchKind::scale: {
        const std::size_t at = program.record(kUnarySize);
        program.put(at, op.out);
        program.put(at + 4, op.a);
        program.put(at + 8, op.c);
        break;
      }
      case BatchKind::mul:
      case BatchKind::div: {
        const std::size_t at = program.record(kBinarySize);
        program.put(at, op.out);
        program.put(at + 4, op.a);
        program.put(at + 8, op.m);
        program.put(at + 16, op.c);
        break;
      }
      case BatchKind::signal: {
        const std::size_t at = program.record(kSignalSize);
        program.put(at, op.out);
        program.put(at + 4, op.a);
        program.put(at + 8, op.source);
        program.put(at + 9, op.function);
        program.put(at + 16, op.c);
        program.put(at + 24, op.offset);
        break;
      }
      case BatchKind::law: {
        const Law& law = laws[op.m];
        double scale = law.saturation, dscale = law.saturation * law.sharpness;
        if (law.kind == ResistorLaw::Kind::atan) {
          // The same products, in the same order, as saturation * (2/pi) * atan(sharpness * f)
          // and saturation * (2/pi) * sharpness / (1 + (sharpness * f)^2).
          scale = law.saturation * (2.0 / std::numbers::pi);
          dscale = law.saturation * (2.0 / std::numbers::pi) * law.sharpness;
        }
        const std::size_t at = program.record(kLawSize);
        program.put(at, op.out);
        program.put(at + 4, op.a);
        program.put(at + 8, law.kind);
        program.put(at + 12, op.m);
        program.put(at + 16, op.c);
        program.put(at + 24, law.sharpness);
        program.put(at + 32, scale);
        program.put(at + 40, dscale);
        break;
      }
      default: {  // a sum
        const std::size_t n = node.terms.size();
        const std::size_t at = program.record(sum_size(n));
        program.put(at, op.out);
        program.put(at + 4, static_cast<std::uint32_t>(n));
        for (std::size_t k = 0; k < n; ++k) {
          program.put(at + 8 + 4 * k, node.terms[k].slot);
          program.put(at + sum_coefficients_at(n) + 8 * k, node.terms[k].coefficient);
        }
        break;
      }
    }
  };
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
        header(n >= 1 && n <= 4 ? static_cast<BatchKind>(static_cast<std::size_t>(BatchKind::sum) + n) : BatchKind::sum,
               last - first);
        for (std::size_t k = first; k < last; ++k) emit(nodes[batch[k]]);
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
        header(BatchKind::sincos, pairs.size() / 2);
        for (std::size_t k = 0; k < pairs.size(); k += 2) {
          const Operation& sine = plan[nodes[pairs[k]].op];
          const Operation& cosine = plan[nodes[pairs[k + 1]].op];
          const std::size_t at = program.record(kSinCosSize);
          program.put(at, sine.out);
          program.put(at + 4, cosine.out);
          program.put(at + 8, sine.a);
          program.put(at + 12, sine.source);
          program.put(at + 16, sine.c);
          program.put(at + 24, sine.offset);
          program.put(at + 32, cosine.c);
          program.put(at + 40, cosine.offset);
        }
      }
      if (!single.empty()) {
        header(BatchKind::signal, single.size());
        for (std::size_t n : single) emit(nodes[n]);
      }
    } else if (static_cast<BatchKind>(best) == BatchKind::law) {
      // One batch per kind of law.
      auto law_kind = [&](std::size_t n) { return laws[plan[nodes[n].op].m].kind; };
      std::stable_sort(batch.begin(), batch.end(), [&](std::size_t a, std::size_t b) {
        return static_cast<int>(law_kind(a)) < static_cast<int>(law_kind(b));
      });
      for (std::size_t first = 0; first < batch.size();) {
        const ResistorLaw::Kind kind = law_kind(batch[first]);
        std::size_t last = first;
        while (last < batch.size() && law_kind(batch[last]) == kind) ++last;
        header(kind == ResistorLaw::Kind::atan   ? BatchKind::law_atan
               : kind == ResistorLaw::Kind::tanh ? BatchKind::law_tanh
                                                 : BatchKind::law_custom,
               last - first);
        for (std::size_t k = first; k < last; ++k) emit(nodes[batch[k]]);
        first = last;
      }
    } else {
      header(static_cast<BatchKind>(best), batch.size());
      for (std::size_t n : batch) emit(nodes[n]);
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

// A scaling y = c*x whose result only junction sums read is folded into them: each term (y, k)
// becomes (x, k*c). Junction coefficients are +-1, so k*c*x rounds exactly as k*(c*x): the folded
// plan gives bit-identical derivatives with fewer operations. Slots that derivatives, power terms
// or signals read keep their operation.
void CompiledBondGraph::Plan::fold_scalings() {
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

std::shared_ptr<const CompiledBondGraph::Plan> CompiledBondGraph::compile(BondGraph graph, CompileOptions options) {
  if (!(std::isfinite(options.energy_atol_scale) && options.energy_atol_scale > 0)) {
    throw InputError("energy_atol_scale", "energy_atol_scale must be finite and > 0");
  }
  auto plan = std::make_shared<Plan>();
  plan->causality = assign_causality(graph);
  plan->graph = std::move(graph);
  plan->options = options;
  plan->compile();
  return plan;
}

CompiledBondGraph::CompiledBondGraph(BondGraph graph, CompileOptions options)
    : CompiledBondGraph(compile(std::move(graph), options)) {}

CompiledBondGraph::CompiledBondGraph(std::shared_ptr<const Plan> plan) : impl_(std::make_unique<Impl>()) {
  if (!plan) throw std::invalid_argument("CompiledBondGraph: null plan");
  impl_->inputs.assign(plan->input_count, 0.0);
  impl_->values.assign(plan->slot_count, 0.0);
  for (const HoistedConstant& c : plan->hoisted_constants) impl_->values[c.slot] = c.value;
  for (const HoistedSignal& s : plan->hoisted_signals) impl_->values[s.slot] = signal_value(s, 0.0);
  impl_->plan = std::move(plan);
}

CompiledBondGraph::~CompiledBondGraph() = default;

const std::shared_ptr<const CompiledBondGraph::Plan>& CompiledBondGraph::plan() const { return impl_->plan; }
const BondGraph& CompiledBondGraph::graph() const { return impl_->plan->graph; }
const std::vector<EffortSetter>& CompiledBondGraph::causality() const { return impl_->plan->causality; }
std::size_t CompiledBondGraph::operation_count() const { return impl_->plan->operation_count; }
std::size_t CompiledBondGraph::rhs_operation_count() const { return impl_->plan->folded_operation_count; }
std::size_t CompiledBondGraph::state_size() const { return impl_->plan->state_names.size(); }
std::vector<std::string> CompiledBondGraph::state_names() const { return impl_->plan->state_names; }

double CompiledBondGraph::atol_scale(std::size_t index) const {
  return index >= impl_->plan->dynamic_states ? impl_->plan->options.energy_atol_scale : 1.0;
}

std::size_t CompiledBondGraph::state_index(const std::string& element_name) const {
  const auto& names = impl_->plan->state_names;
  auto it = std::find(names.begin(), names.end(), element_name);
  if (it == names.end()) throw InputError("states." + element_name, "no state named '" + element_name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

std::vector<double> CompiledBondGraph::initial_state() const {
  const Plan& p = *impl_->plan;
  std::vector<double> x(state_size(), 0.0);
  for (std::size_t i = 0; i < p.dynamic_states; ++i) x[i] = p.graph.elements()[p.state_element[i]].initial;
  return x;
}

std::optional<std::size_t> CompiledBondGraph::supplied_energy_index() const { return impl_->plan->supplied_index; }
std::optional<std::size_t> CompiledBondGraph::dissipated_energy_index() const {
  return impl_->plan->dissipated_index;
}

std::size_t CompiledBondGraph::input_index(const std::string& name) const {
  const auto& names = impl_->plan->graph.inputs();
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw InputError("inputs." + name, "no input named '" + name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

void CompiledBondGraph::set_input(std::size_t index, double value) {
  Impl& w = *impl_;
  w.inputs.at(index) = value;
  for (const HoistedSignal& s : w.plan->hoisted_signals) {
    if (s.input == index) w.values[s.slot] = signal_value(s, value);
  }
}
double CompiledBondGraph::input(std::size_t index) const { return impl_->inputs.at(index); }

void CompiledBondGraph::rhs(double t, std::span<const double> x, std::span<double> xdot) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  p.run<double>(p.folded, t, x.data(), w.values.data(), xdot.data(), w.last_supplied, w.last_dissipated);
}

void CompiledBondGraph::jacobian(double t, std::span<const double> x, std::span<double> jac) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  const std::size_t n = p.state_names.size();
  std::fill(jac.begin(), jac.end(), 0.0);
  // The dual workspace is the thread's, not the instance's: the Jacobian is rare, and keeping it
  // out of every instance keeps instances small.
  thread_local std::vector<Dual> dual_x, dual_values, dxdot;
  dual_x.resize(n);
  dual_values.resize(p.slot_count);
  dxdot.resize(n);
  for (std::size_t i = 0; i < n; ++i) dual_x[i] = Dual{x[i], 0.0};
  // The hoisted slots, as the plan would compute them on dual numbers.
  for (const HoistedConstant& c : p.hoisted_constants) dual_values[c.slot] = Dual{c.value};
  for (const HoistedSignal& s : p.hoisted_signals) dual_values[s.slot] = signal_value(s, Dual{w.inputs[s.input]});
  // Nothing depends on the energy states, so only the dynamic columns are non-zero.
  for (std::size_t j = 0; j < p.dynamic_states; ++j) {
    dual_x[j].d = 1.0;
    Dual sup{}, dis{};
    p.run<Dual>(p.folded, t, dual_x.data(), dual_values.data(), dxdot.data(), sup, dis);
    for (std::size_t i = 0; i < n; ++i) jac[i + j * n] = dxdot[i].d;
    dual_x[j].d = 0.0;
  }
}

void CompiledBondGraph::evaluate(double t, std::span<const double> x) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  thread_local std::vector<double> scratch;
  scratch.resize(p.state_names.size());
  p.run<double>(p.full, t, x.data(), w.values.data(), scratch.data(), w.last_supplied, w.last_dissipated);
}

// A slice of the full plan: the operations that the wanted flows depend on, in plan order, lowered
// like any plan. Each kept operation reads what it reads in the full plan, so its value is the same
// bit for bit.
struct CompiledBondGraph::FlowProbe {
  const Plan* plan = nullptr;
  Program program;
  std::size_t operation_count = 0;
};

std::shared_ptr<const CompiledBondGraph::FlowProbe> CompiledBondGraph::flow_probe(std::span<const std::size_t> bonds) const {
  const Plan& p = *impl_->plan;
  std::vector<bool> needed(p.slot_count, false);
  for (std::size_t bond : bonds) needed[p.flow_slot.at(bond)] = true;
  std::vector<bool> keep(p.ops.size(), false);
  for (std::size_t n = p.ops.size(); n-- > 0;) {
    const Operation& op = p.ops[n];
    if (!needed[op.out]) continue;
    keep[n] = true;
    switch (op.code) {
      case Code::constant:
      case Code::state: break;
      case Code::mul:
      case Code::div: needed[op.m] = true; needed[op.a] = true; break;
      case Code::scale:
      case Code::law: needed[op.a] = true; break;
      case Code::signal:
        if (op.source == Source::slot) needed[op.a] = true;
        break;
      case Code::sum:
        for (std::uint32_t k = op.begin; k < op.end; ++k) needed[p.terms[k].slot] = true;
        break;
    }
  }
  std::vector<Operation> slice;
  for (std::size_t n = 0; n < p.ops.size(); ++n) {
    if (keep[n]) slice.push_back(p.ops[n]);
  }
  auto probe = std::make_shared<FlowProbe>();
  probe->plan = &p;
  probe->operation_count = slice.size();
  probe->program = p.lower(slice, p.terms);
  return probe;
}

std::size_t CompiledBondGraph::operation_count(const FlowProbe& probe) { return probe.operation_count; }

void CompiledBondGraph::evaluate_flows(const FlowProbe& probe, double t, std::span<const double> x) {
  const Plan& p = *impl_->plan;
  if (probe.plan != &p) throw std::invalid_argument("evaluate_flows: the probe belongs to another plan");
  p.run_batches<double>(probe.program, t, x.data(), impl_->values.data());
}

std::size_t CompiledBondGraph::bond_index(const std::string& name) const {
  auto b = impl_->plan->graph.bond_index(name);
  if (!b) throw InputError("bonds." + name, "no bond named '" + name + "'");
  return *b;
}

double CompiledBondGraph::effort(std::size_t bond) const { return impl_->values[impl_->plan->effort_slot.at(bond)]; }
double CompiledBondGraph::flow(std::size_t bond) const { return impl_->values[impl_->plan->flow_slot.at(bond)]; }
double CompiledBondGraph::supplied_power() const { return impl_->last_supplied; }
double CompiledBondGraph::dissipated_power() const { return impl_->last_dissipated; }

double CompiledBondGraph::stored_energy(std::span<const double> x) const {
  const Plan& p = *impl_->plan;
  double e = 0;
  for (std::size_t i = 0; i < p.dynamic_states; ++i) e += p.stored_energy_weight[i] * x[i] * x[i];
  return e;
}

}  // namespace twomr::sim
