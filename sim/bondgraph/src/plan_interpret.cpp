// The interpreter of a plan's byte code (plan_records.hpp), on doubles (rhs, evaluate) and on dual
// numbers (the Jacobian), and the instance calls that run it.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <utility>
#include <vector>

#include "plan.hpp"

namespace twomr::sim {
namespace {

using namespace plan;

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
      [&]<std::size_t... k>(std::index_sequence<k...>) {
        ((acc = acc + load<double>(pc + sum_coefficient_at(K, k)) * v[load<std::uint32_t>(pc + sum_slot_at(k))]), ...);
      }(std::make_index_sequence<K>{});
      v[TWOMR_RECORD_FIELD(SumHeader, out, pc)] = acc;
      pc += sum_size(K);
    } else {
      // Any number of terms, in order, addressed from the ends of the slots and coefficients.
      const std::uint32_t n = TWOMR_RECORD_FIELD(SumHeader, count, pc);
      const std::byte* slot = pc + sum_slot_at(n);
      const std::byte* coefficient = pc + sum_coefficient_at(n, n);
      for_each_from_end(n, [&](std::size_t k) __attribute__((always_inline)) {  // the k-th term from the end
        acc = acc + load<double>(coefficient - sizeof(double) * k) *
                        v[load<std::uint32_t>(slot - sizeof(std::uint32_t) * k)];
      });
      v[TWOMR_RECORD_FIELD(SumHeader, out, pc)] = acc;
      pc += sum_size(n);
    }
  }
  return pc;
}

// The argument of a signal: the time, a state or a slot.
template <class T>
inline T signal_argument(Source source, std::uint32_t a, double t, const T* x, const T* v) {
  T s{};
  switch (source) {
    case Source::time: s = T{t}; break;
    case Source::state: s = x[a]; break;
    case Source::slot: s = v[a]; break;
    case Source::input: break;  // hoisted
  }
  return s;
}

}  // namespace

// `count` resistors with laws of kind L: e = phi(s*f), the law applied to the flow into the
// resistor (s, the sign, is +-1); or capacitors of the one_sided_power law, e = psi(q).
template <plan::LawKind L, class T>
inline const std::byte* CompiledBondGraph::Plan::run_laws(const std::byte* pc, std::uint32_t count, T* v) const {
  using plan::LawRecord;
  for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(LawRecord)) {
    const T f = TWOMR_RECORD_FIELD(LawRecord, sign, pc) * v[TWOMR_RECORD_FIELD(LawRecord, a, pc)];
    const double fv = plan::value_of(f);
    const double sharpness = TWOMR_RECORD_FIELD(LawRecord, sharpness, pc);
    const double scale = TWOMR_RECORD_FIELD(LawRecord, scale, pc);
    T& out = v[TWOMR_RECORD_FIELD(LawRecord, out, pc)];
    if constexpr (std::is_same_v<T, double>) {
      if constexpr (L == plan::LawKind::atan) {
        out = scale * std::atan(sharpness * fv);
      } else if constexpr (L == plan::LawKind::tanh) {
        out = scale * std::tanh(sharpness * fv);
      } else if constexpr (L == plan::LawKind::hunt_crossley) {
        out = std::max(-1.0, sharpness * fv);
      } else if constexpr (L == plan::LawKind::one_sided_power) {
        out = fv > 0 ? scale * std::pow(fv, sharpness) : 0.0;
      } else {
        out = laws[TWOMR_RECORD_FIELD(LawRecord, law, pc)].custom->phi(fv);
      }
    } else {
      const double dscale = TWOMR_RECORD_FIELD(LawRecord, dscale, pc);
      double phi = 0, dphi = 0;
      if constexpr (L == plan::LawKind::atan) {
        const double kf = sharpness * fv;
        phi = scale * std::atan(kf);
        dphi = dscale / (1.0 + kf * kf);
      } else if constexpr (L == plan::LawKind::tanh) {
        const double th = std::tanh(sharpness * fv);
        phi = scale * th;
        dphi = dscale * (1.0 - th * th);
      } else if constexpr (L == plan::LawKind::hunt_crossley) {
        const double cf = sharpness * fv;
        phi = std::max(-1.0, cf);
        dphi = cf > -1.0 ? sharpness : 0.0;
      } else if constexpr (L == plan::LawKind::one_sided_power) {
        // d/dq k q^n = n k q^(n-1), with dscale = n k.
        phi = fv > 0 ? scale * std::pow(fv, sharpness) : 0.0;
        dphi = fv > 0 ? dscale * std::pow(fv, sharpness - 1.0) : 0.0;
      } else {
        const detail::CustomLaw& custom = *laws[TWOMR_RECORD_FIELD(LawRecord, law, pc)].custom;
        phi = custom.phi(fv);
        dphi = custom.dphi_df(fv);
      }
      out = plan::Dual{phi, dphi * f.d};
    }
  }
  return pc;
}

template <class T>
void CompiledBondGraph::Plan::run_batches(const plan::Program& program, double t, const T* x, T* v) const {
  using namespace plan;
  const std::byte* pc = program.code.data();
  const std::byte* const end = pc + program.code.size();
  while (pc != end) {
    const auto kind = TWOMR_RECORD_FIELD(BatchHeader, kind, pc);
    const auto count = TWOMR_RECORD_FIELD(BatchHeader, count, pc);
    pc += sizeof(BatchHeader);
    switch (kind) {
      case BatchKind::state:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(UnaryRecord)) {
          v[TWOMR_RECORD_FIELD(UnaryRecord, out, pc)] =
              TWOMR_RECORD_FIELD(UnaryRecord, c, pc) * x[TWOMR_RECORD_FIELD(UnaryRecord, a, pc)];
        }
        break;
      case BatchKind::scale:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(UnaryRecord)) {
          v[TWOMR_RECORD_FIELD(UnaryRecord, out, pc)] =
              TWOMR_RECORD_FIELD(UnaryRecord, c, pc) * v[TWOMR_RECORD_FIELD(UnaryRecord, a, pc)];
        }
        break;
      case BatchKind::mul:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(BinaryRecord)) {
          v[TWOMR_RECORD_FIELD(BinaryRecord, out, pc)] =
              TWOMR_RECORD_FIELD(BinaryRecord, c, pc) *
              (v[TWOMR_RECORD_FIELD(BinaryRecord, m, pc)] * v[TWOMR_RECORD_FIELD(BinaryRecord, a, pc)]);
        }
        break;
      case BatchKind::div:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(BinaryRecord)) {
          v[TWOMR_RECORD_FIELD(BinaryRecord, out, pc)] =
              TWOMR_RECORD_FIELD(BinaryRecord, c, pc) *
              (v[TWOMR_RECORD_FIELD(BinaryRecord, a, pc)] / v[TWOMR_RECORD_FIELD(BinaryRecord, m, pc)]);
        }
        break;
      case BatchKind::sum1: pc = run_sums<1>(pc, count, v); break;
      case BatchKind::sum2: pc = run_sums<2>(pc, count, v); break;
      case BatchKind::sum3: pc = run_sums<3>(pc, count, v); break;
      case BatchKind::sum4: pc = run_sums<4>(pc, count, v); break;
      case BatchKind::sum: pc = run_sums<0>(pc, count, v); break;
      case BatchKind::signal:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(SignalRecord)) {
          const T s = signal_argument(TWOMR_RECORD_FIELD(SignalRecord, source, pc),
                                      TWOMR_RECORD_FIELD(SignalRecord, a, pc), t, x, v);
          v[TWOMR_RECORD_FIELD(SignalRecord, out, pc)] =
              TWOMR_RECORD_FIELD(SignalRecord, c, pc) * apply_function(TWOMR_RECORD_FIELD(SignalRecord, function, pc), s) +
              T{TWOMR_RECORD_FIELD(SignalRecord, offset, pc)};
        }
        break;
      case BatchKind::sincos:
        for (std::uint32_t i = 0; i < count; ++i, pc += sizeof(SinCosRecord)) {
          const T s = signal_argument(TWOMR_RECORD_FIELD(SinCosRecord, source, pc),
                                      TWOMR_RECORD_FIELD(SinCosRecord, a, pc), t, x, v);
          // Adjacent sin and cos of one argument: the compiler makes them one sincos call, whose
          // results are those of sin and cos.
          const T sine = apply_function(Signal::Function::sin, s);
          const T cosine = apply_function(Signal::Function::cos, s);
          v[TWOMR_RECORD_FIELD(SinCosRecord, out_sin, pc)] =
              TWOMR_RECORD_FIELD(SinCosRecord, c_sin, pc) * sine + T{TWOMR_RECORD_FIELD(SinCosRecord, offset_sin, pc)};
          v[TWOMR_RECORD_FIELD(SinCosRecord, out_cos, pc)] =
              TWOMR_RECORD_FIELD(SinCosRecord, c_cos, pc) * cosine + T{TWOMR_RECORD_FIELD(SinCosRecord, offset_cos, pc)};
        }
        break;
      case BatchKind::law_atan: pc = run_laws<plan::LawKind::atan>(pc, count, v); break;
      case BatchKind::law_tanh: pc = run_laws<plan::LawKind::tanh>(pc, count, v); break;
      case BatchKind::law_custom: pc = run_laws<plan::LawKind::custom>(pc, count, v); break;
      case BatchKind::law_hunt_crossley: pc = run_laws<plan::LawKind::hunt_crossley>(pc, count, v); break;
      case BatchKind::law_power: pc = run_laws<plan::LawKind::one_sided_power>(pc, count, v); break;
      case BatchKind::law: break;  // only a scheduling kind
    }
  }
}

template <class T>
void CompiledBondGraph::Plan::run(const plan::Program& program, double t, const T* x, T* v, T* xdot,
                                  T& supplied_power, T& dissipated_power) const {
  using plan::Derivative;
  using plan::PowerTerm;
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

void CompiledBondGraph::rhs(double t, std::span<const double> x, std::span<double> xdot) {
  Impl& w = *impl_;
  const Plan& p = *w.plan;
  p.run<double>(p.folded, t, x.data(), w.values.data(), xdot.data(), w.last_supplied, w.last_dissipated);
}

// flatten: the dual-number pass (run, run_batches and the laws on Dual) is inlined here, its one
// caller, as it was when all of the plan was one file; called out of line it costs more per column.
[[gnu::flatten]] void CompiledBondGraph::jacobian(double t, std::span<const double> x, std::span<double> jac) {
  using plan::Dual;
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
  for (const plan::HoistedConstant& c : p.hoisted_constants) dual_values[c.slot] = Dual{c.value};
  for (const plan::HoistedSignal& s : p.hoisted_signals) {
    dual_values[s.slot] = plan::signal_value(s, Dual{w.inputs[s.input]});
  }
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
  if (p.eliminated.empty()) return;
  // The eliminated elements' true efforts (flows) follow from the derivatives of the states they
  // were reflected onto; a second pass carries them through the chains, so that every effort and
  // flow is that of the graph as given. The stand-ins' slots go back to 0 for rhs().
  for (const plan::Eliminated& e : p.eliminated) w.values[e.slot] = e.gain * scratch[e.state];
  p.run<double>(p.full, t, x.data(), w.values.data(), scratch.data(), w.last_supplied, w.last_dissipated);
  for (const plan::Eliminated& e : p.eliminated) {
    w.values[e.report_slot] = w.values[e.slot];
    w.values[e.slot] = 0.0;
  }
}

void CompiledBondGraph::evaluate_flows(const FlowProbe& probe, double t, std::span<const double> x) {
  const Plan& p = *impl_->plan;
  if (probe.plan != &p) throw std::invalid_argument("evaluate_flows: the probe belongs to another plan");
  p.run_batches<double>(probe.program, t, x.data(), impl_->values.data());
}

void CompiledBondGraph::evaluate_flows(const FlowProbe& probe, double t, std::span<const double> x,
                                       std::span<double> flows) {
  if (flows.size() != probe.slots.size()) {
    throw std::invalid_argument("evaluate_flows: " + std::to_string(flows.size()) + " flows asked of a probe of " +
                                std::to_string(probe.slots.size()) + " bonds");
  }
  evaluate_flows(probe, t, x);
  const double* values = impl_->values.data();
  for (std::size_t k = 0; k < flows.size(); ++k) flows[k] = values[probe.slots[k]];
}

// The elimination's check (plan_eliminate.cpp) and the DAE path (plan_dae.cpp) run plans too.
template void CompiledBondGraph::Plan::run<double>(const plan::Program&, double, const double*, double*, double*,
                                                   double&, double&) const;
template void CompiledBondGraph::Plan::run<plan::Dual>(const plan::Program&, double, const plan::Dual*, plan::Dual*,
                                                       plan::Dual*, plan::Dual&, plan::Dual&) const;

}  // namespace twomr::sim
