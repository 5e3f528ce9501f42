#pragma once
// The byte code a plan runs as, shared by its writer (plan_lower.cpp) and its reader
// (plan_interpret.cpp): every offset either uses comes from the structs here.
//
// A program is batches of operations of one kind, none of which reads another's result, so that
// each batch is a tight loop (no dispatch per operation). The batches are one byte stream, walked
// by one pointer: a BatchHeader (kind, count), then `count` records of that kind. Every record is
// a multiple of 8 bytes, its doubles 8-byte aligned, and its padding explicit (and zero), so that a
// program's bytes are a function of the plan alone. Records are copied in and out of the stream
// (memcpy): in it they are bytes, not objects of their struct.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "twomr/bondgraph/bond_graph.hpp"

namespace twomr::sim::plan {

// Where a signal's argument comes from; an input's signals are hoisted out of the programs.
enum class Source : std::uint8_t { time, input, state, slot };

// The nonlinear laws a plan runs: the resistor laws (ResistorLaw::Kind but linear, which is a
// scaling) and the capacitor law one_sided_power (CapacitorLaw), applied to a C's displacement.
enum class LawKind : std::uint32_t { atan, tanh, custom, hunt_crossley, one_sided_power };

// law is scheduled as one kind and emitted as law_atan, law_tanh, law_custom, law_hunt_crossley or
// law_power batches; signal as
// signal and sincos (a sine and a cosine of one source) batches; sum as sum1 .. sum4 (unrolled)
// for one to four terms and sum for any other number.
enum class BatchKind : std::uint8_t {
  state, scale, mul, div, signal, law, sum, sum1, sum2, sum3, sum4, law_atan, law_tanh, law_custom, sincos,
  law_hunt_crossley, law_power
};
// The kinds the lowering schedules by (state .. sum); the others are the forms they are emitted as.
constexpr std::size_t kScheduledKinds = static_cast<std::size_t>(BatchKind::sum) + 1;
// sum1 .. sum4: the batch kind of a sum of 1 to 4 terms.
constexpr BatchKind sum_batch_kind(std::size_t terms) {
  return terms >= 1 && terms <= 4 ? static_cast<BatchKind>(static_cast<std::size_t>(BatchKind::sum) + terms)
                                  : BatchKind::sum;
}

struct BatchHeader {
  BatchKind kind;
  std::uint8_t pad[3]{};
  std::uint32_t count;  // records that follow
};

// state: v[out] = c * x[a]; scale: v[out] = c * v[a].
struct UnaryRecord {
  std::uint32_t out;
  std::uint32_t a;
  double c;
};

// mul: v[out] = c * (v[m] * v[a]); div: v[out] = c * (v[a] / v[m]).
struct BinaryRecord {
  std::uint32_t out;
  std::uint32_t a;
  std::uint32_t m;
  std::uint32_t pad{};
  double c;
};

// v[out] = c * function(argument) + offset, the argument the time, x[a] or v[a] by `source`.
struct SignalRecord {
  std::uint32_t out;
  std::uint32_t a;
  Source source;
  std::uint8_t pad[3]{};
  Signal::Function function;
  double c;
  double offset;
};

// The sine and the cosine of one argument, one sincos evaluation:
// v[out_sin] = c_sin * sin(argument) + offset_sin, v[out_cos] = c_cos * cos(argument) + offset_cos.
struct SinCosRecord {
  std::uint32_t out_sin;
  std::uint32_t out_cos;
  std::uint32_t a;
  Source source;
  std::uint8_t pad[3]{};
  double c_sin;
  double offset_sin;
  double c_cos;
  double offset_cos;
};

// A resistor of a nonlinear law, e = phi(sign * f) with f = v[a]: atan and tanh are
// scale * atan|tanh(sharpness * f), with dscale the factor of their derivative; hunt_crossley is
// max(-1, sharpness * f) (sharpness the damping); custom laws are looked up by `law` in the plan's
// laws. A one_sided_power capacitor, e = scale * max(q, 0)^sharpness with q = v[a], dscale =
// scale * sharpness.
struct LawRecord {
  std::uint32_t out;
  std::uint32_t a;
  LawKind kind;
  std::uint32_t law;
  double sign;
  double sharpness;
  double scale;
  double dscale;
};

// A sum of n terms: v[out] = sum over k of coefficient_k * v[slot_k], in order, from +0. The
// SumHeader is followed by the n u32 slots (padded to 8 bytes), then the n f64 coefficients.
struct SumHeader {
  std::uint32_t out;
  std::uint32_t count;  // n
};
constexpr std::size_t sum_slot_at(std::size_t k) { return sizeof(SumHeader) + sizeof(std::uint32_t) * k; }
constexpr std::size_t sum_coefficients_at(std::size_t n) {
  return sizeof(SumHeader) + (sizeof(std::uint32_t) * n + 7) / 8 * 8;
}
constexpr std::size_t sum_coefficient_at(std::size_t n, std::size_t k) {
  return sum_coefficients_at(n) + sizeof(double) * k;
}
constexpr std::size_t sum_size(std::size_t n) { return sum_coefficient_at(n, n); }

template <class R>
constexpr bool kIsRecord = std::is_standard_layout_v<R> && std::is_trivially_copyable_v<R> && sizeof(R) % 8 == 0;
static_assert(kIsRecord<BatchHeader> && sizeof(BatchHeader) == 8);
static_assert(kIsRecord<UnaryRecord> && sizeof(UnaryRecord) == 16);
static_assert(kIsRecord<BinaryRecord> && sizeof(BinaryRecord) == 24);
static_assert(kIsRecord<SignalRecord> && sizeof(SignalRecord) == 32);
static_assert(kIsRecord<SinCosRecord> && sizeof(SinCosRecord) == 48);
static_assert(kIsRecord<LawRecord> && sizeof(LawRecord) == 48);
static_assert(sizeof(SumHeader) == 8);

template <class U>
inline U load(const std::byte* p) {
  U u;
  std::memcpy(&u, p, sizeof u);
  return u;
}

// The field `member` of the record of type `Record` at p, by copy.
#define TWOMR_RECORD_FIELD(Record, member, p) \
  (::twomr::sim::plan::load<decltype(Record::member)>((p) + offsetof(Record, member)))

struct Program {
  std::vector<std::byte> code;

  // Appends a whole record (padding included).
  template <class Record>
  void append(const Record& record) {
    static_assert(kIsRecord<Record>);
    const std::size_t at = code.size();
    code.resize(at + sizeof record);
    std::memcpy(code.data() + at, &record, sizeof record);
  }
  // Appends a zeroed record of `size` bytes (a sum's) and returns its offset.
  std::size_t record(std::size_t size) {
    const std::size_t at = code.size();
    code.resize(at + size);
    return at;
  }
  // Writes into a record already appended.
  template <class U>
  void put(std::size_t at, U value) {
    std::memcpy(code.data() + at, &value, sizeof value);
  }
};

}  // namespace twomr::sim::plan
